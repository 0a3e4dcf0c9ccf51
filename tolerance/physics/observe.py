"""What a run keeps of each roll history: the figures the classifier needs, accumulated step
by step so that no history has to be stored. Shared by the analytical and the 6-DOF kernels,
so that both are judged by the same rule."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, types
from numba.extending import overload

from tolerance.physics.block_kernels import inlined
from tolerance.physics.point_mass import flat_index

# Rows of the observation array (N_OBS, n_vehicles), so that a row is contiguous across
# vehicles (SIMD in the kernels); step indices are stored as floats, -1: never.
FIRST_RES, FIRST_LOW, DWELL, MIN_RATIO, SIGN_CHANGE, P_MAX_Q, PCR_MAX_Q, MAX_GN, ABOVE = range(9)
N_OBS = 9


def new_observations(n: int) -> np.ndarray:
    obs = np.zeros((N_OBS, n))
    obs[FIRST_RES] = obs[FIRST_LOW] = -1.0
    obs[MIN_RATIO] = np.inf
    return obs


def _cell(obs, row, v):
    """The index of observation `row` of column v (compiled code only, see observe_step)."""


@overload(_cell, inline="always")
def _cell_index(obs, row, v):
    if isinstance(v, types.UniTuple):  # (index of row 0, distance between rows) in a flat obs
        return lambda obs, row, v: np.uint64(v[0] + row * v[1])
    return lambda obs, row, v: (row, v)


@njit(cache=True, error_model="numpy")
def observe_step(obs, v, k, before, p, p0, pcr, gn, lock_floor):
    """Fold step k (roll rate p, critical rate pcr, load factor gn) into column v of obs
    (N_OBS, n), or, with v a pair (index of its first row, distance between rows), of a flat
    obs: rows a constant distance apart in a kernel's flat work array, which the compiler can
    tell from its other rows (from a local array it could not, and left the loop scalar).
    `before`: step k is at or before the run's max-q step (a constant where the caller's loop
    has one for every vehicle: its stores are then plain ones, not masked). The steps come in
    order, so p and p_cr at max q are the last ones stored before it: stored at every step
    through it, not under a test of k (which, not unswitched, is a masked store every step).
    Per-vehicle choices are selects rather than branches so that a loop over v vectorises."""
    ratio = abs(p) / pcr
    first_res, above, min_ratio = _cell(obs, FIRST_RES, v), _cell(obs, ABOVE, v), _cell(obs, MIN_RATIO, v)
    first_low, dwell, sign_change = _cell(obs, FIRST_LOW, v), _cell(obs, DWELL, v), _cell(obs, SIGN_CHANGE, v)
    if before:
        crossed = (obs[above] > 0.0) & (ratio <= 1.0) & (obs[first_res] < 0.0)
        obs[first_res] = unmasked(k if crossed else obs[first_res])
        obs[above] = 1.0 if ratio > 1.0 else 0.0
        obs[min_ratio] = unmasked(min(obs[min_ratio], ratio))
        low = (ratio < lock_floor) & (obs[first_low] < 0.0)
        obs[first_low] = unmasked(k if low else obs[first_low])
        obs[dwell] += 1.0 if (lock_floor <= ratio) & (ratio * lock_floor <= 1.0) else 0.0
        obs[sign_change] = unmasked(1.0 if p * p0 < 0.0 else obs[sign_change])
        obs[_cell(obs, P_MAX_Q, v)] = p
        obs[_cell(obs, PCR_MAX_Q, v)] = pcr
    max_gn = _cell(obs, MAX_GN, v)
    obs[max_gn] = unmasked(max(obs[max_gn], gn))


@njit(cache=True, error_model="numpy", inline="always")
def unmasked(x):
    """x, to the bit for every value but -0.0 (which no observation takes), as a value the
    compiler cannot tell is the row's own: a store of "the new value or the row's own" is
    otherwise compiled, in a vectorised loop, as a masked store (vmaskmovpd), several times
    slower on AVX2 than the store it replaces."""
    return x + 0.0


@inlined
def keep_aside(work, o, m, block, flag, observed, kept):
    """The N_OBS observation rows from `observed` copied to `kept` for the first m members of a
    fused kernel's block (at o, rows of `block` in its flat work array) whose row `flag` is > 0:
    those at the max-q step so far, whose observations are the run's "through max q" ones. By
    plain stores where every member's is (all of them before their max q), under the condition
    only where some are: a store under a condition is a masked one, several times slower."""
    flagged = 0.0
    for j in range(m):
        flagged += work[flat_index(o, flag, j, block)] > 0.0
    if flagged == m:
        for r in range(N_OBS):
            for j in range(m):
                work[flat_index(o, kept + r, j, block)] = work[flat_index(o, observed + r, j, block)]
    elif flagged > 0.0:
        for r in range(N_OBS):
            for j in range(m):
                if work[flat_index(o, flag, j, block)] > 0.0:
                    work[flat_index(o, kept + r, j, block)] = work[flat_index(o, observed + r, j, block)]


@dataclass(frozen=True)
class RollResult:
    """Per-vehicle figures of a run, shape (n,), in the order of the input vehicles.

    first_resonance_s : when |p|/p_cr first fell from above 1 to <= 1, by max q (NaN: never)
    dwell_s : time by max q with lock_floor <= |p|/p_cr <= 1/lock_floor (near resonance)
    min_ratio : min |p|/p_cr from t = 0 through max q (early p_cr ~ 0, so this is the closest
        approach to resonance from first resonance on)
    sign_change : p changed sign by max q
    p_max_q_rad_s, p_cr_max_q_rad_s : at max q; max_load_factor_g : over the whole run
    t_max_q_s : (n,); p_history : (n, n_steps) rad/s or None, every step_s."""

    step_s: float
    first_resonance_s: np.ndarray
    dwell_s: np.ndarray
    min_ratio: np.ndarray
    sign_change: np.ndarray
    p_max_q_rad_s: np.ndarray
    p_cr_max_q_rad_s: np.ndarray
    max_load_factor_g: np.ndarray
    t_max_q_s: np.ndarray
    p_history: np.ndarray | None

    @classmethod
    def from_observations(cls, obs, step_s, max_q_step, p_history=None) -> RollResult:
        first = obs[FIRST_RES]
        return cls(
            step_s=step_s,
            first_resonance_s=np.where(first >= 0, first * step_s, np.nan),
            dwell_s=obs[DWELL] * step_s,
            min_ratio=obs[MIN_RATIO],
            sign_change=obs[SIGN_CHANGE] > 0,
            p_max_q_rad_s=obs[P_MAX_Q],
            p_cr_max_q_rad_s=obs[PCR_MAX_Q],
            max_load_factor_g=obs[MAX_GN],
            t_max_q_s=max_q_step * step_s,
            p_history=p_history,
        )

    @property
    def ratio_max_q(self) -> np.ndarray:
        return np.abs(self.p_max_q_rad_s) / self.p_cr_max_q_rad_s

    @property
    def reached(self) -> np.ndarray:
        return np.isfinite(self.first_resonance_s)
