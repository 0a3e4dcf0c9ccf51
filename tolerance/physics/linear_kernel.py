"""The linear-dynamic model's integration (its equations are tolerance.physics.linear's): the
RK4 step both its kernels take (angular_step), and the kernel on stored flight conditions.

Classical RK4 with a fixed step, the flight conditions interpolated linearly in time between
the trajectory's samples. The compiled kernel walks blocks of vehicles, the time loop outside
and the vehicles inside (SIMD), blocks over the cores; each vehicle reads the row of its own
trajectory, so a block need not share one. Every step is fed to observe.observe_step. The fused
kernel (tolerance.physics.linear_fused) makes the same steps with the same functions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tolerance.physics.block_kernels import block_kernel, run_blocks
from tolerance.physics.linear import (
    BLOCK,
    E_LOAD,
    E_PCR,
    K_SPIN,
    N_COEF,
    N_CONST,
    N_EQ,
    N_FLIGHT,
    N_STATE,
    S_ALPHA,
    S_BETA,
    S_OMEGA_IM,
    S_OMEGA_RE,
    S_P,
    AngularState,
    _coefficients,
    _inertia,
    _observed,
    _rates,
    block_tilted,
    entry_rows,
    flight_table,
    inlined,
    vehicle_constants,
)
from tolerance.physics.observe import N_OBS, RollResult, new_observations, observe_step
from tolerance.physics.roll import RollVehicles
from tolerance.physics.trajectory import FlightConditions

# Rows of a block's workspace (N_WORK, BLOCK): constants, state, observations, coefficients
# at a step's start, flight conditions at its middle and end, p_i, last and max-q steps,
# largest |p|.
W_CONST = 0
W_STATE = W_CONST + N_CONST
W_OBS = W_STATE + N_STATE
W_NOW = W_OBS + N_OBS
W_MID, W_END = W_NOW + N_COEF, W_NOW + N_COEF + N_FLIGHT
W_P0 = W_END + N_FLIGHT
W_LAST, W_MAX_Q, W_TOP = W_P0 + 1, W_P0 + 2, W_P0 + 3
N_WORK = W_TOP + 1
# Columns of a kept history: p, beta, alpha (offset frame), p_cr, g_N.
H_P, H_BETA, H_ALPHA, H_PCR, H_LOAD = range(5)
N_HIST = 5

@inlined
def interpolate(lo, hi, w):
    """A flight condition at weight w of the way from one sample (lo) to the next (hi)."""
    return lo + w * (hi - lo)


@inlined
def _at(table, g, t, sample_dt):
    """The flight conditions (F_*) of trajectory g at time t, linear in time between samples."""
    x = t / sample_dt
    i = min(int(x), table.shape[1] - 2)
    w = x - i
    lo, hi = table[g, i], table[g, i + 1]
    return (
        interpolate(lo[0], hi[0], w), interpolate(lo[1], hi[1], w), interpolate(lo[2], hi[2], w),
        interpolate(lo[3], hi[3], w), interpolate(lo[4], hi[4], w), interpolate(lo[5], hi[5], w),
        interpolate(lo[6], hi[6], w), interpolate(lo[7], hi[7], w), interpolate(lo[8], hi[8], w),
    )  # fmt: skip


@inlined
def _gather(table, traj, t, sample_dt, m, out):
    """The flight conditions of a block's first m vehicles, each on its own trajectory, at time
    t into the rows of out (N_FLIGHT, BLOCK)."""
    for j in range(m):
        f = _at(table, traj[j], t, sample_dt)
        for r in range(N_FLIGHT):
            out[r, j] = f[r]


@inlined
def _column(out, j):
    """Column j of the gathered flight conditions, as _at gives them."""
    return out[0, j], out[1, j], out[2, j], out[3, j], out[4, j], out[5, j], out[6, j], out[7, j], out[8, j]

@inlined
def store_coefficients(e, j, coefficients, observed):
    """Keep vehicle j's coefficients and observed factors in column j of e (N_COEF, BLOCK)."""
    for r in range(N_EQ):
        e[r, j] = coefficients[r]
    e[E_PCR, j], e[E_LOAD, j] = observed

@inlined
def angular_step(x, j, now, f_mid, f_end, c, dt, tilted):
    """One RK4 step of vehicle j's state x[:, j]: the coefficients at the step's start in
    now[:, j], the flight conditions at its middle and end f_mid, f_end (F_*). Leaves the
    coefficients at the end in now[:, j], for the next step. `tilted`: a constant where called
    (the block's vehicles have a tilt or unequal inertias, or none has)."""
    spin, h2, h6, inertia = c[K_SPIN, j], 0.5 * dt, dt / 6.0, _inertia(c, j, tilted)
    start = (now[0, j], now[1, j], now[2, j], now[3, j], now[4, j], now[5, j], now[6, j], now[7, j])
    mid, end = _coefficients(f_mid, c, j), _coefficients(f_end, c, j)
    y0, y1, y2, y3, y4 = x[S_BETA, j], x[S_ALPHA, j], x[S_OMEGA_RE, j], x[S_OMEGA_IM, j], x[S_P, j]
    a0, a1, a2, a3, a4 = _rates(y0, y1, y2, y3, y4, start, spin, inertia, tilted)
    b0, b1, b2, b3, b4 = _rates(y0 + h2 * a0, y1 + h2 * a1, y2 + h2 * a2, y3 + h2 * a3, y4 + h2 * a4, mid, spin, inertia, tilted)
    e0, e1, e2, e3, e4 = _rates(y0 + h2 * b0, y1 + h2 * b1, y2 + h2 * b2, y3 + h2 * b3, y4 + h2 * b4, mid, spin, inertia, tilted)
    f0, f1, f2, f3, f4 = _rates(y0 + dt * e0, y1 + dt * e1, y2 + dt * e2, y3 + dt * e3, y4 + dt * e4, end, spin, inertia, tilted)
    x[S_BETA, j] = y0 + h6 * (a0 + 2.0 * (b0 + e0) + f0)
    x[S_ALPHA, j] = y1 + h6 * (a1 + 2.0 * (b1 + e1) + f1)
    x[S_OMEGA_RE, j] = y2 + h6 * (a2 + 2.0 * (b2 + e2) + f2)
    x[S_OMEGA_IM, j] = y3 + h6 * (a3 + 2.0 * (b3 + e3) + f3)
    x[S_P, j] = y4 + h6 * (a4 + 2.0 * (b4 + e4) + f4)
    store_coefficients(now, j, end, _observed(f_end, c, j))


@inlined
def _advance_same(x, m, now, f_mid, f_end, c, dt, tilted):
    """angular_step for the block's first m vehicles, on the same flight conditions."""
    for j in range(m):
        angular_step(x, j, now, f_mid, f_end, c, dt, tilted)


@inlined
def _advance_gathered(x, m, now, f_mid, f_end, c, dt, tilted):
    """angular_step for the block's first m vehicles, each on its gathered flight conditions (_gather)."""
    for j in range(m):
        angular_step(x, j, now, _column(f_mid, j), _column(f_end, j), c, dt, tilted)

@inlined
def _load(x, j, e, running):
    """g_N from the actual incidence (Eq. 22) of vehicle j; 0 once its run has ended (running
    False), so that nothing after the end counts."""
    return e[E_LOAD, j] * np.sqrt(x[S_BETA, j] * x[S_BETA, j] + x[S_ALPHA, j] * x[S_ALPHA, j]) if running else 0.0


@inlined
def observe_vehicle(ob, j, k, max_q_step, x, now, p0, last, top, lock_floor):
    """Fold step k of vehicle j into its observations, and its |p| into top[j] (the largest
    roll rate of its run, for the stability check)."""
    running = k <= last[j]
    observe_step(ob, j, k, max_q_step, x[S_P, j], p0[j], now[E_PCR, j], _load(x, j, now, running), lock_floor)
    top[j] = max(top[j], abs(x[S_P, j])) if running else top[j]


@block_kernel(fastmath={"contract"})
def _linear_kernel(
    first, stop, table, sample_dt, dt, traj, order, last_step, max_q_step, const, state, lock_floor, obs, max_roll_rate,
    history,
):  # fmt: skip
    """The vehicles order[b BLOCK : (b + 1) BLOCK] of the blocks b in [first, stop). state :
    (N_STATE, n) at entry (linear.entry_rows); history :
    (n, n_steps + 1, N_HIST) every step (columns H_*), or empty.

    A block's vehicles live in the rows of one workspace of BLOCK columns: every access in the
    loops over j is then a constant distance from every other, so that the compiler proves
    them independent and vectorises without runtime alias checks. (Contracting a * b + c into
    one rounding is the only licence taken with floating point.)"""
    keep = history.shape[0] == order.size
    for b in range(first, stop):
        vs = order[b * BLOCK : min((b + 1) * BLOCK, order.size)]
        m = vs.size
        work = np.zeros((N_WORK, BLOCK))
        c, x, ob = work[W_CONST : W_CONST + N_CONST], work[W_STATE : W_STATE + N_STATE], work[W_OBS : W_OBS + N_OBS]
        now, f_mid, f_end = work[W_NOW : W_NOW + N_COEF], work[W_MID : W_MID + N_FLIGHT], work[W_END : W_END + N_FLIGHT]
        p0, last, mqs, top = work[W_P0], work[W_LAST], work[W_MAX_Q], work[W_TOP]
        tr = np.empty(m, dtype=np.int64)
        for j in range(m):
            tr[j], last[j], mqs[j] = traj[vs[j]], last_step[vs[j]], max_q_step[vs[j]]
            # by loops: a slice assignment compiles numba's shape-mismatch message (1.8 s cold)
            for r in range(N_CONST):
                c[r, j] = const[r, vs[j]]
            for r in range(N_STATE):
                x[r, j] = state[r, vs[j]]
            for r in range(N_OBS):
                ob[r, j] = obs[r, vs[j]]
            p0[j] = x[S_P, j]
        same, tilted = np.all(tr == tr[0]), block_tilted(c, m)
        lo_q, hi_q, n_steps = int(mqs[:m].min()), int(mqs[:m].max()), int(last[:m].max())
        _gather(table, tr, 0.0, sample_dt, m, f_end)
        for j in range(m):
            f = _column(f_end, j)
            store_coefficients(now, j, _coefficients(f, c, j), _observed(f, c, j))
        for k in range(n_steps + 1):
            if lo_q == hi_q or k < lo_q or k > hi_q:
                # every vehicle on the same side of its max-q step: one step number for all,
                # so that observe_step's branch is the same across the loop
                mq = hi_q if k <= hi_q else lo_q
                for j in range(m):
                    observe_vehicle(ob, j, k, mq, x, now, p0, last, top, lock_floor)
            else:
                for j in range(m):
                    observe_vehicle(ob, j, k, mqs[j], x, now, p0, last, top, lock_floor)
            if keep:
                for j in range(m):
                    row = history[vs[j], k]
                    row[H_P], row[H_BETA], row[H_ALPHA] = x[S_P, j], x[S_BETA, j], x[S_ALPHA, j]
                    row[H_PCR], row[H_LOAD] = now[E_PCR, j], _load(x, j, now, k <= last[j])
            if k == n_steps:
                break
            # a literal `tilted`: the block's loop compiled with or without the inertial terms
            if same:  # one trajectory: its conditions read once, the same for every vehicle
                mid, end = _at(table, tr[0], (k + 0.5) * dt, sample_dt), _at(table, tr[0], (k + 1.0) * dt, sample_dt)
                if tilted:
                    _advance_same(x, m, now, mid, end, c, dt, True)
                else:
                    _advance_same(x, m, now, mid, end, c, dt, False)
            else:
                _gather(table, tr, (k + 0.5) * dt, sample_dt, m, f_mid)
                _gather(table, tr, (k + 1.0) * dt, sample_dt, m, f_end)
                if tilted:
                    _advance_gathered(x, m, now, f_mid, f_end, c, dt, True)
                else:
                    _advance_gathered(x, m, now, f_mid, f_end, c, dt, False)
        for j in range(m):
            for r in range(N_OBS):
                obs[r, vs[j]] = ob[r, j]
            max_roll_rate[vs[j]] = top[j]


@dataclass(frozen=True)
class LinearRun:
    """result : the figures of every vehicle; max_roll_rate_rad_s : (n,) the largest |p| of
    each run (for the stability check); history : (n, n_steps + 1, N_HIST) every step (columns
    H_*; after a vehicle's run ends, frozen conditions and g_N = 0), or None."""

    result: RollResult
    max_roll_rate_rad_s: np.ndarray
    history: np.ndarray | None


def integrate_linear(
    flight: FlightConditions,
    vehicles: RollVehicles,
    start: AngularState,
    step_s: float,
    max_q_time_s: np.ndarray,
    lock_floor: float,
    keep_history: bool = False,
) -> LinearRun:
    """Integrate the angular motion and p(t) of every vehicle by RK4 with step_s.

    flight : its rows the trajectories, vehicles.traj indexes them; max_q_time_s : (n_traj,)
    the time of max q of each (the classifier's max-q step is the nearest step, at most the
    last); with keep_history, every step of p, beta, alpha (offset frame), p_cr and g_N."""
    traj = np.ascontiguousarray(vehicles.traj, dtype=np.int64)
    n = traj.size
    last_traj = np.floor(flight.last * flight.step_s / step_s + 1e-9).astype(np.int64)
    max_q_traj = np.where(flight.max_q_index() == flight.last, last_traj,
                          np.minimum(np.rint(max_q_time_s / step_s).astype(np.int64), last_traj))  # fmt: skip
    last_step, max_q_step = last_traj[traj], max_q_traj[traj]
    history = np.zeros((n, int(last_step.max()) + 1, N_HIST) if keep_history else (0, 0, N_HIST))
    obs, top = new_observations(n), np.zeros(n)
    order = np.argsort(traj, kind="stable")  # neighbours in a block read the same trajectory rows
    run_blocks(_linear_kernel, -(-n // BLOCK), flight_table(flight), flight.step_s, step_s, traj, order, last_step,
               max_q_step, vehicle_constants(vehicles), entry_rows(start, vehicles), lock_floor, obs, top,
               history)  # fmt: skip
    result = RollResult.from_observations(obs, step_s, max_q_step, history[:, :, H_P] if keep_history else None)
    return LinearRun(result, top, history if keep_history else None)
