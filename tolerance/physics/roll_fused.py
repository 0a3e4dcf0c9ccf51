"""The analytical roll program's fused kernel: each vehicle's point-mass trajectory integrated in
its block alongside its p (tolerance.physics.roll), stored nowhere.

The stored path (roll.integrate_roll) integrates every trajectory first and reads each
vehicle's row. This kernel makes the same samples with the same functions (point_mass.step and
point_mass.sample) and the same roll steps (roll's functions), so a vehicle's figures are those
of the stored path to the bit (tests/unit/test_roll.py). Its max q is not known in advance:
every step is observed as if it were through max q, and the figures "through max q" are copied
aside after the step each new highest q belongs to.
"""

from __future__ import annotations

import numpy as np

from tolerance.physics import observe, point_mass
from tolerance.physics.block_kernels import block_kernel, inlined, run_blocks
from tolerance.physics.observe import N_OBS, RollResult, new_observations
from tolerance.physics.offset_frame import RollVehicles
from tolerance.physics.point_mass import C_SAMPLE_STEP, END, MID, S_COEFFICIENTS, S_Q, S_RHO, S_V
from tolerance.physics.roll import _observe_and_step, _tilted, start_slot
from tolerance.physics.roll_terms import (  # fmt: skip
    ASIDE, BLOCK, K_MAX, K_TOP, KEPT, LAST, N_FUSED, N_TERMS, OBSERVED, PM, Q_TOP, QBAR, ROW, TERMS, _flight_terms_of, _ix,
    _set_terms, _start,
)
from tolerance.physics.trajectory import PointMasses


@inlined
def _take(work, o, m, k, s, slot, at):
    """The fused kernel's sample 2k + s of its block (its trajectories' rows `at`, MID or END):
    the roll equation's terms into slot `slot` (roll.start_slot), the highest q and the last
    valid sample. Called with literal s, slot and `at`, so that every row is a constant: the
    compiler then knows that the rows do not overlap, without tests that would be too many to
    vectorise the loops."""
    for j in range(m):
        q, rho, v = work[_ix(o, PM + at + S_Q, j)], work[_ix(o, PM + at + S_RHO, j)], work[_ix(o, PM + at + S_V, j)]
        c = PM + at + S_COEFFICIENTS
        terms = _flight_terms_of(work, o, j, q, rho, v, work[_ix(o, c + 1, j)], work[_ix(o, c + 2, j)], work[_ix(o, c + 3, j)],
                                 work[_ix(o, c + 4, j)], work[_ix(o, c + 5, j)])  # fmt: skip
        _set_terms(work, o, j, slot, terms, q, work[_ix(o, c, j)])
    for j in range(m):  # apart: loops of fewer rows vectorise
        qbar, alive = work[_ix(o, TERMS + slot * N_TERMS + QBAR, j)], work[_ix(o, PM + point_mass.ALIVE, j)]
        if (alive > 0.0) & ((s == 0) | (qbar > work[_ix(o, Q_TOP, j)])):
            work[_ix(o, Q_TOP, j)], work[_ix(o, K_TOP, j)] = qbar, k + 1.0 if s > 0 else 0.0
        work[_ix(o, LAST, j)] += alive if s > 0 else 0.0


@block_kernel
def _fused_kernel(
    first, stop, h0, v0, gamma0, drag, density, tables, nodes, cells, air, constants, n_samples, per_vehicle, lock_floor,
    fresh, work, obs, max_q_step,
):  # fmt: skip
    """Each vehicle's point-mass trajectory (point_mass.step, the arguments up to n_samples as
    PointMasses.arguments) and RK4 of its p, vehicle i in block i // BLOCK, for the
    blocks [first, stop), into obs[:, i] and max_q_step[i]; work : (n_blocks * N_FUSED * ROW,)
    the blocks' rows.

    Max q is the first highest q of the valid samples, its step (i + 1) // 2 for sample i
    (at most the last step), as FlightConditions.max_q_index and integrate_roll have it: the
    observations are made as if every step were through max q, and copied aside after the
    step each new highest q belongs to; the load factor's maximum is the whole run's."""
    dt = 2.0 * constants[C_SAMPLE_STEP]
    arrays = (drag, density, tables, nodes, cells, air, constants)
    for b in range(first, stop):
        o, lo = b * N_FUSED * ROW, b * BLOCK
        members, again = np.empty(BLOCK, dtype=np.int64), np.empty(BLOCK, dtype=np.int64)
        m = min(BLOCK, h0.size - lo)
        for j in range(m):
            members[j] = lo + j
        _start(work, o, m, members, per_vehicle, fresh)
        pm = o + PM * ROW  # the block's trajectories
        point_mass.start(work, pm, lo, m, np.int64(ROW), h0, v0, gamma0)
        for j in range(m):
            work[_ix(o, LAST, j)], work[_ix(o, K_TOP, j)], work[_ix(o, K_MAX, j)] = 0.0, 0.0, 0.0
        tilted = _tilted(work, o, m)
        for k in range((n_samples - 1) // 2 + 1):
            for s in range(0 if k == 0 else 1, min(3, n_samples - 2 * k)):  # samples 2k + s
                # a slot number the compiler sees as a constant: constant rows (see _take)
                if s == 0:
                    point_mass.sample(work, pm, lo, m, np.int64(ROW), np.int64(END), np.bool_(True), again, *arrays)
                    _take(work, o, m, k, 0, 0, END)
                elif s == 1:  # the step makes samples 2k + 1 and 2k + 2
                    point_mass.step(work, pm, lo, m, np.int64(ROW), again, *arrays)
                    _take(work, o, m, k, 1, 1, MID)
                elif start_slot(k) == 0:  # the step's end
                    _take(work, o, m, k, 2, 2, END)
                else:
                    _take(work, o, m, k, 2, 0, END)
            for j in range(m):
                last, top = work[_ix(o, LAST, j)], work[_ix(o, K_TOP, j)]
                # step k is the max-q step so far: a new highest q at samples 2k - 1 or 2k, or at
                # 2k + 1 where that is the last valid sample
                work[_ix(o, ASIDE, j)] = (last >= 2 * k) & ((top == k) | ((top == k + 1) & (last < 2 * k + 2)))
                if work[_ix(o, ASIDE, j)] > 0.0:
                    work[_ix(o, K_MAX, j)] = k
            if tilted:
                _observe_and_step(work, o, m, k, k, lock_floor, dt, False, True, False)
            else:
                _observe_and_step(work, o, m, k, k, lock_floor, dt, False, False, False)
            observe.keep_aside(work, o, m, np.int64(ROW), np.int64(ASIDE), np.int64(OBSERVED), np.int64(KEPT))
            running = 0
            for j in range(m):  # apart: a count in a loop above keeps it from vectorising
                running += work[_ix(o, LAST, j)] >= 2 * k + 2
            if running == 0:
                break
        for j in range(m):
            for r in range(N_OBS):
                obs[r, lo + j] = work[_ix(o, (OBSERVED if r == observe.MAX_GN else KEPT) + r, j)]
            max_q_step[lo + j] = work[_ix(o, K_MAX, j)]


def integrate_roll_fused(entries: PointMasses, vehicles: RollVehicles, lock_floor: float) -> RollResult:
    """integrate_roll for vehicles that each fly their own point-mass trajectory, entry i
    for vehicle i (vehicles.traj unused), integrated alongside p without being stored."""
    obs, max_q_step = np.empty((N_OBS, entries.n)), np.zeros(entries.n, dtype=np.int64)
    n_blocks = -(-entries.n // BLOCK)
    run_blocks(_fused_kernel, n_blocks, *entries.arguments, entries.n_samples, vehicles.per_vehicle(), lock_floor,
               new_observations(1)[:, 0], np.empty(n_blocks * N_FUSED * ROW), obs, max_q_step)  # fmt: skip
    return RollResult.from_observations(obs, 2.0 * entries.step_s, max_q_step)
