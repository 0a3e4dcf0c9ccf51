"""The linear-dynamic roll model: the linearised angular motion of a spinning vehicle (the
paper's Eq. 1, written first order in body axes) integrated together with the roll equation
(Eq. 21) along the point-mass trajectory. Where the analytical program (tolerance.physics.roll)
puts the incidence on its rolling trim at every instant, here the trim builds up at the damping
rate of the angular motion, as in the 6-DOF.

In the frame of the c.g. offset (offset along +Y), with delta = beta + i alpha, Omega = -r + i q:
  delta_dot = -a delta - i p delta + Omega
  Omega_dot = [(-C_n0' + i C_m0) + C_m_alpha delta + C_mq (d / 2V) Omega] / I' - i p k Omega
  p_dot     = C_N_alpha Im(delta) dY q S / I_x + C_lp (p d / 2V) q S d / I_x + C_l0 q S d / I_x
a = (C_N_alpha - C_A) q S / (m V) (the lift slope), I' = I / (q S d), k = (I - I_x) / I,
C_n0' = C_n0 - C_A dY / d; docs/linear-model.md derives them from the 6-DOF's equations.
A tilted principal axis (products P = I_xy + i I_xz) and unequal transverse inertias (I the
mean, Q = I_yz + i (I_y - I_z) / 2, all in the offset frame) add (Eqs. L9-L11 there)
  Omega_dot = (1 - d) / (1 - |Q / I|^2) [R + p Q Omega* / I - P p^2 / I],  d: z -> i (Q / I) z*
  p_dot    += [Im(P* Omega_dot) + p Re(P* Omega) - Re(Q Omega*^2)] / I_x
with R the right-hand side above: Omega* makes the equations real two-axis ones, no longer
complex-linear; a block of vehicles without either keeps the equations above. delta_dot takes
the kinematics of the total angle of attack, exact at large trims (Eq. L12, physics.incidence).
The inputs (flight conditions F_*, vehicle constants K_*, entry state): linear_constants.

Classical RK4 with a fixed step, the flight conditions interpolated linearly in time between
the trajectory's samples. The compiled kernel walks blocks of vehicles, the time loop outside
and the vehicles inside (SIMD), blocks over the cores; each vehicle reads the row of its own
trajectory, so a block need not share one. Every step is fed to observe.observe_step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from tolerance.physics.block_kernels import block_kernel, run_blocks
from tolerance.physics.incidence import tangential_turn
from tolerance.physics.linear_constants import (  # fmt: skip
    F_AXIAL, F_DAMP, F_LIFT, F_NORMAL, F_PCR, F_Q, F_ROLL_DAMP, F_ROLL_TORQUE, F_STIFF, K_AXIAL, K_DAMP, K_DET, K_DJ,
    K_LIFT, K_LOAD, K_MOMENT, K_PCR, K_PITCH, K_RHO, K_ROLL, K_ROLL_DAMP, K_ROLL_DJ, K_ROLL_TORQUE, K_ROLL_XY, K_ROLL_XZ,
    K_ROLL_YZ, K_SPIN, K_TILT_Y, K_TILT_Z, K_TILTED, K_YAW, N_CONST, N_FLIGHT, N_STATE, X_DELTA_IM, X_DELTA_RE, X_OMEGA_IM,
    X_OMEGA_RE, X_P, AngularState, entry_rows, flight_table,
    vehicle_constants,
)
from tolerance.physics.observe import N_OBS, RollResult, new_observations, observe_step
from tolerance.physics.offset_frame import RollVehicles
from tolerance.physics.trajectory import FlightConditions

BLOCK = 64  # vehicles a block: its workspace stays in the L1 cache (measured best of 32-256)
# What a vehicle keeps of one time: the N_EQ coefficients of the equations (in the order
# _coefficients gives them), p_cr (Eq. 18) and g_N per unit |delta| (Eq. 22).
E_LIFT, E_STIFF, E_DAMP, E_TRIM_RE, E_TRIM_IM, E_ROLL, E_ROLL_DAMP, E_TORQUE = range(8)
N_EQ = 8
E_PCR, E_LOAD = N_EQ, N_EQ + 1
N_COEF = N_EQ + 2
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
# RK4 stability: the stability region of classical RK4 reaches |h s| ~ 2.78 for the lightly
# damped modes of the angular motion.
RK4_LIMIT = 2.78
# Roll rates the step must carry, as a multiple of the highest p_cr along the trajectory: a
# supercritical roll-up of the reference vehicle reaches 1.6 p_cr at max q.
SPIN_MARGIN = 2.0




# The kernel's helpers: compiled into it (no wrapper for Python), with contraction of a * b + c.
inlined = njit(forceinline=True, no_cpython_wrapper=True, error_model="numpy", fastmath={"contract"})


@inlined
def _interpolate(lo, hi, w):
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
        _interpolate(lo[0], hi[0], w), _interpolate(lo[1], hi[1], w), _interpolate(lo[2], hi[2], w),
        _interpolate(lo[3], hi[3], w), _interpolate(lo[4], hi[4], w), _interpolate(lo[5], hi[5], w),
        _interpolate(lo[6], hi[6], w), _interpolate(lo[7], hi[7], w), _interpolate(lo[8], hi[8], w),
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
def _coefficients(f, c, j):
    """(a, C_m_alpha / I', C_mq (d/2V) / I', Re and Im of the trim moment / I', roll torque per
    unit alpha / I_x, roll damping / I_x, roll torque at p = 0 / I_x) of vehicle j, from flight
    conditions f (F_*) and its constants c[:, j]."""
    q = f[F_Q]
    return (
        f[F_LIFT] * c[K_LIFT, j],
        f[F_STIFF] * c[K_MOMENT, j],
        f[F_DAMP] * c[K_DAMP, j],
        f[F_AXIAL] * c[K_AXIAL, j] + q * c[K_YAW, j],
        q * c[K_PITCH, j],
        f[F_NORMAL] * c[K_ROLL, j],
        f[F_ROLL_DAMP] * c[K_ROLL_DAMP, j],
        f[F_ROLL_TORQUE] * c[K_ROLL_TORQUE, j],
    )


@inlined
def _observed(f, c, j):
    """(p_cr (Eq. 18), g_N per unit |delta| (Eq. 22)) of vehicle j."""
    return f[F_PCR] * c[K_PCR, j], f[F_NORMAL] * c[K_LOAD, j]


@inlined
def _store(e, j, coefficients, observed):
    """Keep vehicle j's coefficients and observed factors in column j of e (N_COEF, BLOCK)."""
    for r in range(N_EQ):
        e[r, j] = coefficients[r]
    e[E_PCR, j], e[E_LOAD, j] = observed


@inlined
def _rates(dr, di, wr, wi, p, coefficients, spin, inertia, tilted):
    """d/dt of (Re delta, Im delta, Re Omega, Im Omega, p); with `tilted` (a constant where it is
    called) the terms of a tilt and unequal inertias, constants `inertia` (K_DJ .. K_ROLL_YZ)."""
    a, stiff, damp, trim_re, trim_im, roll, roll_damp, torque = coefficients
    turn_re, turn_im = tangential_turn(dr, di, wr, wi)  # Eq. L12: the total incidence's kinematics
    d_re, d_im = -a * dr + p * di + wr + turn_re, -a * di - p * dr + wi + turn_im
    w_re = trim_re + stiff * dr + damp * wr + p * spin * wi
    w_im = trim_im + stiff * di + damp * wi - p * spin * wr
    p_dot = roll * di + roll_damp * p + torque
    if not tilted:
        return d_re, d_im, w_re, w_im, p_dot
    dj, rho, det, tilt_y, tilt_z, roll_xy, roll_xz, roll_dj, roll_yz = inertia
    # Eq. L11 less its Omega_dot term: p Re(P* Omega) - Re(Q Omega*^2), over I_x
    p_dot += p * (roll_xy * wr + roll_xz * wi) - roll_dj * wr * wi + roll_yz * (wi * wi - wr * wr)
    # Eq. L9: the parametric term p Q Omega* / I, the body-fixed inertial moment -P p^2 / I and
    # the products' share of the roll acceleration, i P p_dot / I
    pp = p * p
    w_re += p * (rho * wr + dj * wi) - tilt_y * pp - tilt_z * p_dot
    w_im += p * (dj * wr - rho * wi) - tilt_z * pp + tilt_y * p_dot
    # Eq. L10: the inverse transverse tensor, I (1 + d)^-1 = (1 - d) / (1 - |Q / I|^2)
    w_re, w_im = ((1.0 + dj) * w_re - rho * w_im) * det, ((1.0 - dj) * w_im - rho * w_re) * det
    # Eq. L11's Im(P* Omega_dot) / I_x (the coupling, second order in P, closed here)
    return d_re, d_im, w_re, w_im, p_dot + roll_xy * w_im - roll_xz * w_re


@inlined
def _inertia(c, j, tilted):
    """Vehicle j's constants K_DJ .. K_ROLL_YZ, read only where `tilted`."""
    if not tilted:
        return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    return (c[K_DJ, j], c[K_RHO, j], c[K_DET, j], c[K_TILT_Y, j], c[K_TILT_Z, j], c[K_ROLL_XY, j], c[K_ROLL_XZ, j],
            c[K_ROLL_DJ, j], c[K_ROLL_YZ, j])  # fmt: skip


@inlined
def _advance(x, j, now, f_mid, f_end, c, dt, tilted):
    """One RK4 step of vehicle j's state x[:, j]: the coefficients at the step's start in
    now[:, j], the flight conditions at its middle and end f_mid, f_end (F_*). Leaves the
    coefficients at the end in now[:, j], for the next step. `tilted`: a constant where called
    (the block's vehicles have a tilt or unequal inertias, or none has)."""
    spin, h2, h6, inertia = c[K_SPIN, j], 0.5 * dt, dt / 6.0, _inertia(c, j, tilted)
    start = (now[E_LIFT, j], now[E_STIFF, j], now[E_DAMP, j], now[E_TRIM_RE, j], now[E_TRIM_IM, j], now[E_ROLL, j],
             now[E_ROLL_DAMP, j], now[E_TORQUE, j])  # fmt: skip
    mid, end = _coefficients(f_mid, c, j), _coefficients(f_end, c, j)
    y0, y1, y2, y3, y4 = x[X_DELTA_RE, j], x[X_DELTA_IM, j], x[X_OMEGA_RE, j], x[X_OMEGA_IM, j], x[X_P, j]
    a0, a1, a2, a3, a4 = _rates(y0, y1, y2, y3, y4, start, spin, inertia, tilted)
    b0, b1, b2, b3, b4 = _rates(y0 + h2 * a0, y1 + h2 * a1, y2 + h2 * a2, y3 + h2 * a3, y4 + h2 * a4, mid, spin, inertia, tilted)
    e0, e1, e2, e3, e4 = _rates(y0 + h2 * b0, y1 + h2 * b1, y2 + h2 * b2, y3 + h2 * b3, y4 + h2 * b4, mid, spin, inertia, tilted)
    f0, f1, f2, f3, f4 = _rates(y0 + dt * e0, y1 + dt * e1, y2 + dt * e2, y3 + dt * e3, y4 + dt * e4, end, spin, inertia, tilted)
    x[X_DELTA_RE, j] = y0 + h6 * (a0 + 2.0 * (b0 + e0) + f0)
    x[X_DELTA_IM, j] = y1 + h6 * (a1 + 2.0 * (b1 + e1) + f1)
    x[X_OMEGA_RE, j] = y2 + h6 * (a2 + 2.0 * (b2 + e2) + f2)
    x[X_OMEGA_IM, j] = y3 + h6 * (a3 + 2.0 * (b3 + e3) + f3)
    x[X_P, j] = y4 + h6 * (a4 + 2.0 * (b4 + e4) + f4)
    _store(now, j, end, _observed(f_end, c, j))


@inlined
def _advance_same(x, m, now, f_mid, f_end, c, dt, tilted):
    """_advance for the block's first m vehicles, on the same flight conditions."""
    for j in range(m):
        _advance(x, j, now, f_mid, f_end, c, dt, tilted)


@inlined
def _advance_gathered(x, m, now, f_mid, f_end, c, dt, tilted):
    """_advance for the block's first m vehicles, each on its gathered flight conditions (_gather)."""
    for j in range(m):
        _advance(x, j, now, _column(f_mid, j), _column(f_end, j), c, dt, tilted)


@inlined
def block_tilted(c, m):
    """Whether any of a block's first m vehicles has a tilt or unequal inertias (K_TILTED)."""
    tilted = False
    for j in range(m):
        tilted |= c[K_TILTED, j] > 0.0
    return tilted


@inlined
def _load(x, j, e, running):
    """g_N from the actual incidence (Eq. 22) of vehicle j; 0 once its run has ended (running
    False), so that nothing after the end counts."""
    return e[E_LOAD, j] * np.sqrt(x[X_DELTA_RE, j] * x[X_DELTA_RE, j] + x[X_DELTA_IM, j] * x[X_DELTA_IM, j]) if running else 0.0


@inlined
def _observe(ob, j, k, max_q_step, x, now, p0, last, top, lock_floor):
    """Fold step k of vehicle j into its observations, and its |p| into top[j] (the largest
    roll rate of its run, for the stability check)."""
    running = k <= last[j]
    observe_step(ob, j, k, max_q_step, x[X_P, j], p0[j], now[E_PCR, j], _load(x, j, now, running), lock_floor)
    top[j] = max(top[j], abs(x[X_P, j])) if running else top[j]


@block_kernel(fastmath={"contract"})
def _linear_kernel(
    first, stop, table, sample_dt, dt, traj, order, last_step, max_q_step, const, state, lock_floor, obs, max_roll_rate,
    history,
):  # fmt: skip
    """The vehicles order[b BLOCK : (b + 1) BLOCK] of the blocks b in [first, stop). state :
    (5, n) rows Re delta, Im delta, Re Omega, Im Omega, p at entry; history :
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
            p0[j] = x[X_P, j]
        same, tilted = np.all(tr == tr[0]), block_tilted(c, m)
        lo_q, hi_q, n_steps = int(mqs[:m].min()), int(mqs[:m].max()), int(last[:m].max())
        _gather(table, tr, 0.0, sample_dt, m, f_end)
        for j in range(m):
            f = _column(f_end, j)
            _store(now, j, _coefficients(f, c, j), _observed(f, c, j))
        for k in range(n_steps + 1):
            if lo_q == hi_q or k < lo_q or k > hi_q:
                # every vehicle on the same side of its max-q step: one step number for all,
                # so that observe_step's branch is the same across the loop
                mq = hi_q if k <= hi_q else lo_q
                for j in range(m):
                    _observe(ob, j, k, mq, x, now, p0, last, top, lock_floor)
            else:
                for j in range(m):
                    _observe(ob, j, k, mqs[j], x, now, p0, last, top, lock_floor)
            if keep:
                for j in range(m):
                    row = history[vs[j], k]
                    row[H_P], row[H_BETA], row[H_ALPHA] = x[X_P, j], x[X_DELTA_RE, j], x[X_DELTA_IM, j]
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


def peak_stiffness(flight: FlightConditions, traj: np.ndarray) -> np.ndarray:
    """-C_m_alpha q at its peak along the trajectory of each vehicle (n,), lb/ft^2."""
    return np.max(-flight.cma * flight.q_psf, axis=1)[traj]


def fastest_frequency(stiffness: np.ndarray, vehicles: RollVehicles, roll_rate_rad_s: np.ndarray | None = None) -> np.ndarray:
    """Upper bound of the body-axis frequency of the angular motion along each vehicle's
    trajectory (n,), rad/s: the larger root |s| of s^2 + i p (1 + k) s - (C_m_alpha / I' + k p^2)
    = 0 (Eq. 1 undamped, body axes), |s| = |p| (1 + k) / 2 + [p^2 (1 - k)^2 / 4 + w_n^2]^(1/2)
    with w_n^2 = -C_m_alpha q S d / I at its largest (stiffness (n,): -C_m_alpha q there,
    peak_stiffness), and |p| the given roll rates (n,) or, before a run, up to SPIN_MARGIN
    times the largest p_cr or |p_i|, whichever is higher."""
    const = vehicle_constants(vehicles)
    k = const[K_SPIN]
    if roll_rate_rad_s is None:
        roll_rate_rad_s = np.maximum(np.abs(vehicles.p0_rad_s), SPIN_MARGIN * np.sqrt(stiffness) * const[K_PCR])
    p = np.abs(roll_rate_rad_s)
    return p * (1.0 + k) / 2.0 + np.sqrt((p * (1.0 - k) / 2.0) ** 2 + stiffness * const[K_MOMENT])
