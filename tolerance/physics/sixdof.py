"""Rigid-body (6-DOF) re-entry of spinning vehicles, the check on the analytical roll program:
the integrator (the state's layout and the entry states in tolerance.physics.sixdof_state, the
equations of motion in tolerance.physics.sixdof_equations).

Fixed-step RK4, the quaternion renormalised after every step. Every step is fed to
observe.observe_step, the rule of the analytical program, so both are judged alike.

The kernel is batched like the analytical one: blocks of vehicles spread over the cores, the
time loop outside and the vehicles inside, each quantity of a block a row of a fixed-length
array so that the loops over the vehicles vectorise. A vehicle's figures do not depend on the
block it flies in (tests/unit/test_sixdof.py). The block's size and its arrays live here, beside
the kernel that allocates them: numba's cache of a kernel knows only its own file, and the
Python side sizes the blocks from the same constant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numba import njit

from tolerance.physics.aero import AeroTables
from tolerance.physics.atmosphere import AtmosphereTable
from tolerance.physics.block_kernels import block_kernel, ir_inlined, run_blocks
from tolerance.physics.observe import N_OBS, P_MAX_Q, PCR_MAX_Q, new_observations, observe_step
from tolerance.physics.sixdof_equations import COEFFICIENTS, N_WORK, W_COEF, altitude, block_derivative, kernel_inputs
from tolerance.physics.sixdof_state import (
    A_CMA, A_GN, A_H, A_MACH, A_Q, A_U, A_V, A_VB, A_W, AREA, H_AUX, H_CONDITIONS, H_PCR, H_POSITION, H_QUATERNION, H_RATES,
    H_ROLL_RATE, H_STATE, H_T, H_VELOCITY, J_XX, J_YY, J_ZZ, LENGTH, N_AUX, N_HIST, N_PAR, N_STATE, P0, QUATERNION, RATES, S_E0,
    S_E1, S_E2, S_E3, S_P, S_X, S_Y, S_Z, VELOCITY, POSITION, RigidVehicles, initial_state,
)  # fmt: skip
from tolerance.physics.trajectory import Earth
from tolerance.physics.trim import critical_roll_rate

# The 6-DOF's public names, for `from tolerance.physics import sixdof as six` (six.H_STATE, ...).
__all__ = ["A_CMA", "A_GN", "A_H", "A_MACH", "A_Q", "A_U", "A_V", "A_VB", "A_W", "H_AUX", "H_CONDITIONS", "H_PCR", "H_POSITION",
           "H_QUATERNION", "H_RATES", "H_ROLL_RATE", "H_STATE", "H_T", "H_VELOCITY", "N_AUX", "N_HIST", "N_STATE", "POSITION",
           "QUATERNION", "RATES", "S_Z", "VELOCITY", "RigidVehicles", "SixDofRun", "derivative", "initial_state", "integrate_sixdof"]  # fmt: skip


BLOCK = 64  # the most vehicles in a block of the kernel (its arrays' row length)


@ir_inlined
def copy_column(dst, jd, src, js):
    """dst[:, jd] = src[:, js] (2-D), row by row: a slice assignment would compile numba's
    shape-mismatch message (half the kernel's compile time)."""
    for i in range(dst.shape[0]):
        dst[i, jd] = src[i, js]


@ir_inlined
def new_block(vs, state0, par, coef, atm, n_nodes):
    """The vehicles vs of a block in arrays of row length BLOCK, a row per quantity: states,
    parameters, Mach tables, atmosphere rows and the derivative's scratch rows (holding the
    coefficients when the Mach table has one node)."""
    s, pv, cv = np.empty((N_STATE, BLOCK)), np.empty((N_PAR, BLOCK)), np.empty((len(COEFFICIENTS), BLOCK, n_nodes))
    at, work = np.empty(BLOCK, dtype=np.int64), np.empty((N_WORK, BLOCK))
    for j in range(vs.size):
        copy_column(s, j, state0, vs[j])
        copy_column(pv, j, par, vs[j])
        at[j] = atm[vs[j]]
        for c in range(len(COEFFICIENTS)):
            for i in range(n_nodes):
                cv[c, j, i] = coef[c, vs[j], i]
            work[W_COEF + c, j] = cv[c, j, 0]  # kept when the table has one node
    return s, pv, cv, at, work


@njit(cache=True, error_model="numpy")
def _derivatives(state0, par, coef, nodes, atm, log_rho, rho, sound, width, h0, dh, radius, g0, frozen, ds, aux):
    """ds (N_STATE, n) and aux (N_AUX, n) at the states state0 (N_STATE, n), block by block."""
    for lo in range(0, state0.shape[1], BLOCK):
        vs = np.arange(lo, min(lo + BLOCK, state0.shape[1]))
        s, pv, cv, at, work = new_block(vs, state0, par, coef, atm, nodes.size)
        out, conditions = np.empty((N_STATE, BLOCK)), np.empty((N_AUX, BLOCK))
        block_derivative(s, vs.size, pv, cv, nodes, at, log_rho, rho, sound, width, h0, dh, radius, g0, frozen, out,
                         conditions, work, True)  # fmt: skip
        for j in range(vs.size):
            copy_column(ds, vs[j], out, j)
            copy_column(aux, vs[j], conditions, j)


def derivative(state, vehicles: RigidVehicles, aero: AeroTables, atmosphere: AtmosphereTable, earth: Earth,
               frozen: bool = False) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """d(state)/dt (n, N_STATE) at the states (n, N_STATE) of n vehicles (RigidVehicles), the
    equations tolerance.physics.sixdof integrates, and the flight conditions there (n, N_AUX),
    columns A_*."""
    n = state.shape[0]
    ds, aux = np.empty((N_STATE, n)), np.empty((N_AUX, n))
    _derivatives(*kernel_inputs(state, vehicles, aero, atmosphere, earth), frozen, ds, aux)
    return ds.T, aux.T



@ir_inlined
def _observe(k, m, s, aux, pv, mq, pcr, ob, lock_floor):
    """Step k's p_cr (Eq. 18) of the m vehicles, and its figures folded into ob (in a loop of its
    own: p_cr's loop vectorises, observe_step's per-vehicle max-q test does not)."""
    for j in range(m):
        pcr[j] = critical_roll_rate(aux[A_CMA, j], aux[A_Q, j], pv[AREA, j], pv[LENGTH, j], 0.5 * (pv[J_YY, j] + pv[J_ZZ, j]),
                                    pv[J_XX, j])  # fmt: skip
    for j in range(m):
        # A finished vehicle (frozen, past its max q) changes nothing: max g_N at the same state.
        observe_step(ob, j, k, k <= mq[j], s[S_P, j], pv[P0, j], pcr[j], aux[A_GN, j], lock_floor)


@ir_inlined
def _record(history, vs, k, m, dt, stride, done, s, aux, pcr):
    """Step k of the running vehicles into their history rows (columns H_*)."""
    for j in range(m):
        if not done[j]:
            row = history[vs[j], k // stride]
            row[H_T], row[H_PCR] = k * dt, pcr[j]
            for i in range(N_STATE):
                row[H_STATE + i] = s[i, j]
            for i in range(N_AUX):
                row[H_AUX + i] = aux[i, j]


@njit(cache=True, error_model="numpy")
def _fly(
    vs, state0, par, coef, nodes, atm, log_rho, rho, sound, width, h0, dh, radius, g0, frozen, dt, n_max, end_alt,
    max_q_step, lock_floor, stride, obs, last, history,
):  # fmt: skip
    """Integrate the vehicles vs (at most BLOCK) together, the time loop outside and the
    vehicles inside. A vehicle's run ends at the step whose successor falls to end_alt (or at
    n_max); from then on its state is frozen and only carried along (its history no longer
    written), the block stopping with its last vehicle. Where a run ends before its
    max_q_step (n,), that becomes its last step and the figures at max q those of that step
    (as a run with that max q would give)."""
    keep = history.shape[0] == state0.shape[1]
    m = vs.size
    s, pv, cv, at, work = new_block(vs, state0, par, coef, atm, nodes.size)
    ob, mq = np.empty((N_OBS, BLOCK)), np.empty(BLOCK, dtype=np.int64)
    aux, scratch = np.empty((N_AUX, BLOCK)), np.empty((N_AUX, BLOCK))
    y, stages = np.empty((N_STATE, BLOCK)), np.empty((4, N_STATE, BLOCK))
    pcr, final, done = np.empty(BLOCK), np.zeros(BLOCK, dtype=np.int64), np.zeros(BLOCK, dtype=np.bool_)
    for j in range(m):
        copy_column(ob, j, obs, vs[j])
        mq[j] = max_q_step[vs[j]]
    running = m
    for k in range(n_max + 1):
        # Classical RK4, one stage per pass (at the last step only the first, at s).
        for stage in range(4 if k < n_max else 1):
            if stage > 0:
                factor = dt if stage == 3 else 0.5 * dt
                for i in range(N_STATE):
                    for j in range(m):
                        y[i, j] = s[i, j] + factor * stages[stage - 1, i, j]
            at_state, conditions = (y, scratch) if stage > 0 else (s, aux)
            block_derivative(at_state, m, pv, cv, nodes, at, log_rho, rho, sound, width, h0, dh, radius, g0, frozen,
                             stages[stage], conditions, work, stage == 0)  # fmt: skip
            if stage > 0:
                continue
            _observe(k, m, s, aux, pv, mq, pcr, ob, lock_floor)
            if keep and k % stride == 0:
                _record(history, vs, k, m, dt, stride, done, s, aux, pcr)
        if k < n_max:
            k1, k2, k3, k4 = stages[0], stages[1], stages[2], stages[3]
            for i in range(N_STATE):
                for j in range(m):
                    y[i, j] = s[i, j] + dt / 6.0 * (k1[i, j] + 2.0 * k2[i, j] + 2.0 * k3[i, j] + k4[i, j])
            for j in range(m):
                inv_norm = 1.0 / np.sqrt(y[S_E0, j] * y[S_E0, j] + y[S_E1, j] * y[S_E1, j] + y[S_E2, j] * y[S_E2, j] + y[S_E3, j] * y[S_E3, j])
                for i in range(S_E0, S_E3 + 1):
                    y[i, j] *= inv_norm
        for j in range(m):
            if not done[j] and (k == n_max or altitude(y[S_X, j], y[S_Y, j], y[S_Z, j], radius) <= end_alt):
                done[j], final[j], running = True, k, running - 1
                if k < mq[j]:
                    ob[P_MAX_Q, j], ob[PCR_MAX_Q, j], mq[j] = s[S_P, j], pcr[j], k
        if running == 0:
            break
        for i in range(N_STATE):
            for j in range(m):
                s[i, j] = s[i, j] if done[j] else y[i, j]
    for j in range(m):
        copy_column(obs, vs[j], ob, j)
        last[vs[j]], max_q_step[vs[j]] = final[j], mq[j]


@block_kernel
def _sixdof_kernel(
    first, stop, state0, par, coef, nodes, atm, log_rho, rho, sound, width, h0, dh, radius, g0, frozen, dt, n_max, end_alt,
    max_q_step, lock_floor, stride, order, size, obs, last, history,
):  # fmt: skip
    """_fly over the blocks b in [first, stop) of `size` vehicles, order[b size:(b + 1) size]."""
    for b in range(first, stop):
        _fly(order[b * size : (b + 1) * size], state0, par, coef, nodes, atm, log_rho, rho, sound, width, h0, dh, radius, g0,
             frozen, dt, n_max, end_alt, max_q_step, lock_floor, stride, obs, last, history)  # fmt: skip


@dataclass(frozen=True)
class SixDofRun:
    """obs : observe.py's figures (N_OBS, n), every step; last_step, max_q_step : (n,) the last
    valid step and the step the figures take as max q (no later than the last);
    history : (n, n_samples, N_HIST) every `stride` steps (columns H_*), or None."""

    step_s: float
    stride: int
    obs: np.ndarray
    last_step: np.ndarray
    max_q_step: np.ndarray
    history: np.ndarray | None


def integrate_sixdof(
    state0: np.ndarray,
    vehicles: RigidVehicles,
    aero: AeroTables,
    atmosphere: AtmosphereTable,
    earth: Earth,
    step_s: float,
    max_time_s: float,
    end_altitude_ft: float,
    max_q_step: np.ndarray,
    lock_floor: float,
    history_stride: int = 0,
    frozen: bool = False,
) -> SixDofRun:
    """Integrate n vehicles from state0 (n, N_STATE) by RK4 with step_s until the altitude falls to
    end_altitude_ft or max_time_s. aero holds one table row per vehicle; max_q_step (n,) is the
    step taken as max q by the classifier (a vehicle whose run ends before it takes max q at
    its last step, as the analytical program clips it). history_stride > 0 keeps every
    that-many-th step. frozen holds speed and altitude (the angular motion at fixed conditions)."""
    n_max = int(np.floor(max_time_s / step_s + 1e-9))
    stride, keep = max(int(history_stride), 1), history_stride > 0
    n = state0.shape[0]
    max_q_step = np.array(max_q_step, dtype=np.int64)
    history = np.zeros((n, n_max // stride + 1, N_HIST) if keep else (0, 0, N_HIST))
    obs, last = new_observations(n), np.zeros(n, dtype=np.int64)
    # Vehicles of like max q (like trajectories) side by side, in blocks of at most BLOCK, at
    # least one a thread.
    order = np.argsort(max_q_step, kind="stable")
    size = max(min(BLOCK, -(-n // numba.get_num_threads())), 1)
    run_blocks(_sixdof_kernel, -(-n // size), *kernel_inputs(state0, vehicles, aero, atmosphere, earth), frozen, step_s,
               n_max, end_altitude_ft, max_q_step, lock_floor, stride, order, size, obs, last, history)  # fmt: skip
    history = history[:, : int(last.max()) // stride + 1] if keep else None
    return SixDofRun(step_s, stride, obs, last, max_q_step, history)
