"""Models that record whole histories (JSBSim, external simulations): a history of p, p_cr and
g_N judged by the rule every model shares (tolerance.physics.observe, .classify)."""

from __future__ import annotations

import numpy as np
from numba import njit

from tolerance.models.batch import Batch, body_inertia
from tolerance.physics.observe import RollResult, new_observations, observe_step
from tolerance.physics.trim import critical_roll_rate


@njit(cache=True, error_model="numpy")
def _fold(obs, p, pcr, gn, p0, max_q_step, lock_floor):
    for k in range(p.size):
        observe_step(obs, 0, k, k <= max_q_step, p[k], p0, pcr[k], gn[k], lock_floor)


def observe_history(one: Batch, p: np.ndarray, p_cr: np.ndarray, g_n: np.ndarray, max_q_step: int) -> tuple[np.ndarray, int]:
    """The figures (N_OBS,) of vehicle 0 of `one` from its history at steps k = 0..n-1 (arrays
    (n,): rad/s, rad/s, g), and the max-q step they take: `max_q_step`, or the last step when
    the history ends first (as the analytical program clips it)."""
    max_q_step = min(int(max_q_step), p.size - 1)
    obs = new_observations(1)
    _fold(obs, *(np.ascontiguousarray(a, dtype=float) for a in (p, p_cr, g_n)), float(one["entry.roll_rate_rad_s"][0]),
          max_q_step, one.config.classifier.lock_floor)  # fmt: skip
    return obs[:, 0], max_q_step


def critical_rate(one: Batch, q_psf: np.ndarray, cma: np.ndarray) -> np.ndarray:
    """p_cr of vehicle 0 of `one` (Eq. 18 with the mean transverse inertia, as every model takes
    it: docs/physics.md) along histories of q and C_m_alpha, rad/s."""
    roll, pitch, yaw, _, _ = body_inertia(one)
    return critical_roll_rate(cma, q_psf, one["mass.reference_area_ft2"][0], one["mass.reference_length_ft"][0],
                              0.5 * (pitch[0] + yaw[0]), roll[0])  # fmt: skip


def result(obs: list[np.ndarray], step_s: np.ndarray | float, max_q_step: list[int]) -> RollResult:
    """RollResult of n vehicles from their figures (n lists of N_OBS) and steps (s, scalar or (n,))."""
    stacked = np.stack(obs, axis=1) if obs else new_observations(0)
    return RollResult.from_observations(stacked, step_s, np.asarray(max_q_step, dtype=np.int64))
