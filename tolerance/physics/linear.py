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

from tolerance.physics.block_kernels import block_kernel, ir_inlined, run_blocks
from tolerance.physics.linear_equations import inlined, rates
from tolerance.physics.linear_constants import (  # fmt: skip
    F_AXIAL, F_DAMP, F_LIFT, F_NORMAL, F_PCR, F_Q, F_ROLL_DAMP, F_ROLL_TORQUE, F_STIFF, K_AXIAL, K_DAMP, K_DET, K_DJ,
    K_LIFT, K_LOAD, K_MOMENT, K_PCR, K_PITCH, K_RHO, K_ROLL, K_ROLL_DAMP, K_ROLL_DJ, K_ROLL_TORQUE, K_ROLL_XY, K_ROLL_XZ,
    K_ROLL_YZ, K_SPIN, K_TILT_Y, K_TILT_Z, K_TILTED, K_YAW, N_CONST, N_FLIGHT, N_STATE, X_DELTA_IM, X_DELTA_RE, X_OMEGA_IM,
    X_OMEGA_RE, X_P, AngularState, entry_rows, flight_table,
    vehicle_constants,
)
from tolerance.physics.observe import N_OBS, RollResult, new_observations, observe_step, unmasked
from tolerance.physics.offset_frame import RollVehicles
from tolerance.physics.point_mass import indexer
from tolerance.physics.trajectory import FlightConditions

BLOCK = 64  # vehicles a block: its workspace stays in the L1 cache (measured best of 32-256)
# What a vehicle keeps of one time: the N_EQ coefficients of the equations (in the order
# _coefficients gives them), p_cr (Eq. 18) and g_N per unit |delta| (Eq. 22).
E_LIFT, E_STIFF, E_DAMP, E_TRIM_RE, E_TRIM_IM, E_ROLL, E_ROLL_DAMP, E_TORQUE = range(8)
N_EQ = 8
E_PCR, E_LOAD = N_EQ, N_EQ + 1
N_COEF = N_EQ + 2
# Rows of a block's workspace, a flat argument of the kernels indexed by _ix (point_mass.flat_index:
# rows a constant distance apart, so that the loops over vehicles vectorise without run-time
# tests of overlap): constants, state, observations, coefficients at a step's start, flight
# conditions at its middle and end (gathered, when the block's vehicles have trajectories of their
# own), p_i, last and max-q steps, largest |p|.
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

# A row's length in the workspace: BLOCK and a cache line more, so that rows eight apart are not
# 4 KB apart (a load then waits on an earlier store to the other: 4K aliasing).
ROW = BLOCK + 8
_ix = indexer(ROW)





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
def _gather(w, o, table, traj, t, sample_dt, m, rows):
    """The flight conditions of a block's first m vehicles, each on its own trajectory
    (traj[j]), at time t into its rows `rows` (W_MID or W_END) + F_*."""
    for j in range(m):
        f = _at(table, traj[j], t, sample_dt)
        for r in range(N_FLIGHT):
            w[_ix(o, rows + r, j)] = f[r]


@inlined
def _column(w, o, j, rows):
    """Vehicle j's gathered flight conditions (rows W_MID or W_END), as _at gives them."""
    return (w[_ix(o, rows, j)], w[_ix(o, rows + 1, j)], w[_ix(o, rows + 2, j)], w[_ix(o, rows + 3, j)],
            w[_ix(o, rows + 4, j)], w[_ix(o, rows + 5, j)], w[_ix(o, rows + 6, j)], w[_ix(o, rows + 7, j)],
            w[_ix(o, rows + 8, j)])  # fmt: skip


@ir_inlined
def _k(w, o, j, row):
    """Vehicle j's constant K_* `row`."""
    return w[_ix(o, W_CONST + row, j)]


@inlined
def _coefficients(f, w, o, j):
    """(a, C_m_alpha / I', C_mq (d/2V) / I', Re and Im of the trim moment / I', roll torque per
    unit alpha / I_x, roll damping / I_x, roll torque at p = 0 / I_x) of vehicle j, from flight
    conditions f (F_*) and its constants (rows W_CONST + K_*)."""
    q = f[F_Q]
    return (
        f[F_LIFT] * _k(w, o, j, K_LIFT),
        f[F_STIFF] * _k(w, o, j, K_MOMENT),
        f[F_DAMP] * _k(w, o, j, K_DAMP),
        f[F_AXIAL] * _k(w, o, j, K_AXIAL) + q * _k(w, o, j, K_YAW),
        q * _k(w, o, j, K_PITCH),
        f[F_NORMAL] * _k(w, o, j, K_ROLL),
        f[F_ROLL_DAMP] * _k(w, o, j, K_ROLL_DAMP),
        f[F_ROLL_TORQUE] * _k(w, o, j, K_ROLL_TORQUE),
    )


@inlined
def _observed(f, w, o, j):
    """(p_cr (Eq. 18), g_N per unit |delta| (Eq. 22)) of vehicle j."""
    return f[F_PCR] * _k(w, o, j, K_PCR), f[F_NORMAL] * _k(w, o, j, K_LOAD)


@inlined
def _store(w, o, j, coefficients, observed):
    """Keep vehicle j's coefficients and observed factors in its rows W_NOW + E_*."""
    for r in range(N_EQ):
        w[_ix(o, W_NOW + r, j)] = coefficients[r]
    w[_ix(o, W_NOW + E_PCR, j)], w[_ix(o, W_NOW + E_LOAD, j)] = observed


@inlined
def _inertia(w, o, j, tilted):
    """Vehicle j's constants K_DJ .. K_ROLL_YZ, read only where `tilted`."""
    if not tilted:
        return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    return (_k(w, o, j, K_DJ), _k(w, o, j, K_RHO), _k(w, o, j, K_DET), _k(w, o, j, K_TILT_Y), _k(w, o, j, K_TILT_Z),
            _k(w, o, j, K_ROLL_XY), _k(w, o, j, K_ROLL_XZ), _k(w, o, j, K_ROLL_DJ), _k(w, o, j, K_ROLL_YZ))  # fmt: skip


@inlined
def _x(o, j, row):
    """Index of vehicle j's state X_* `row`."""
    return _ix(o, W_STATE + row, j)


@inlined
def _advance(w, o, j, f_mid, f_end, dt, tilted):
    """One RK4 step of vehicle j's state (rows W_STATE + X_*): the coefficients at the step's
    start in its rows W_NOW, the flight conditions at its middle and end f_mid, f_end (F_*).
    Leaves the coefficients at the end in W_NOW, for the next step. `tilted`: a constant where
    called (the block's vehicles have a tilt or unequal inertias, or none has)."""
    spin, h2, h6, inertia = _k(w, o, j, K_SPIN), 0.5 * dt, dt / 6.0, _inertia(w, o, j, tilted)
    start = (w[_ix(o, W_NOW + E_LIFT, j)], w[_ix(o, W_NOW + E_STIFF, j)], w[_ix(o, W_NOW + E_DAMP, j)],
             w[_ix(o, W_NOW + E_TRIM_RE, j)], w[_ix(o, W_NOW + E_TRIM_IM, j)], w[_ix(o, W_NOW + E_ROLL, j)],
             w[_ix(o, W_NOW + E_ROLL_DAMP, j)], w[_ix(o, W_NOW + E_TORQUE, j)])  # fmt: skip
    mid, end = _coefficients(f_mid, w, o, j), _coefficients(f_end, w, o, j)
    y0, y1, y2 = w[_x(o, j, X_DELTA_RE)], w[_x(o, j, X_DELTA_IM)], w[_x(o, j, X_OMEGA_RE)]
    y3, y4 = w[_x(o, j, X_OMEGA_IM)], w[_x(o, j, X_P)]
    a0, a1, a2, a3, a4 = rates(y0, y1, y2, y3, y4, start, spin, inertia, tilted)
    b0, b1, b2, b3, b4 = rates(y0 + h2 * a0, y1 + h2 * a1, y2 + h2 * a2, y3 + h2 * a3, y4 + h2 * a4, mid, spin, inertia, tilted)
    e0, e1, e2, e3, e4 = rates(y0 + h2 * b0, y1 + h2 * b1, y2 + h2 * b2, y3 + h2 * b3, y4 + h2 * b4, mid, spin, inertia, tilted)
    f0, f1, f2, f3, f4 = rates(y0 + dt * e0, y1 + dt * e1, y2 + dt * e2, y3 + dt * e3, y4 + dt * e4, end, spin, inertia, tilted)
    w[_x(o, j, X_DELTA_RE)] = y0 + h6 * (a0 + 2.0 * (b0 + e0) + f0)
    w[_x(o, j, X_DELTA_IM)] = y1 + h6 * (a1 + 2.0 * (b1 + e1) + f1)
    w[_x(o, j, X_OMEGA_RE)] = y2 + h6 * (a2 + 2.0 * (b2 + e2) + f2)
    w[_x(o, j, X_OMEGA_IM)] = y3 + h6 * (a3 + 2.0 * (b3 + e3) + f3)
    w[_x(o, j, X_P)] = y4 + h6 * (a4 + 2.0 * (b4 + e4) + f4)
    _store(w, o, j, end, _observed(f_end, w, o, j))


@inlined
def _advance_same(w, o, m, f_mid, f_end, dt, tilted):
    """_advance for the block's first m vehicles, on the same flight conditions."""
    for j in range(m):
        _advance(w, o, j, f_mid, f_end, dt, tilted)


@inlined
def _advance_gathered(w, o, m, dt, tilted):
    """_advance for the block's first m vehicles, each on its gathered flight conditions (_gather)."""
    for j in range(m):
        _advance(w, o, j, _column(w, o, j, W_MID), _column(w, o, j, W_END), dt, tilted)


@inlined
def block_tilted(w, o, m):
    """Whether any of a block's first m vehicles has a tilt or unequal inertias (K_TILTED)."""
    tilted = False
    for j in range(m):
        tilted |= _k(w, o, j, K_TILTED) > 0.0
    return tilted


@inlined
def _load(w, o, j, running):
    """g_N from the actual incidence (Eq. 22) of vehicle j; 0 once its run has ended (running
    False), so that nothing after the end counts."""
    dr, di = w[_x(o, j, X_DELTA_RE)], w[_x(o, j, X_DELTA_IM)]
    return w[_ix(o, W_NOW + E_LOAD, j)] * np.sqrt(dr * dr + di * di) if running else 0.0


@inlined
def _observe(w, o, j, k, before, lock_floor):
    """Fold step k of vehicle j into its observations (rows W_OBS; `before`: k at or before its
    max-q step), and its |p| into W_TOP (the largest roll rate of its run, for the stability
    check)."""
    running = k <= w[_ix(o, W_LAST, j)]
    p = w[_x(o, j, X_P)]
    observe_step(w, (o + W_OBS * ROW + j, ROW), k, before, p, w[_ix(o, W_P0, j)], w[_ix(o, W_NOW + E_PCR, j)],
                 _load(w, o, j, running), lock_floor)  # fmt: skip
    # no store under a condition: |p| >= 0 = the largest |p|'s start, so a run that has ended adds 0
    # (and unmasked, else the compiler stores only where |p| is the larger: a masked store)
    w[_ix(o, W_TOP, j)] = unmasked(max(w[_ix(o, W_TOP, j)], abs(p) if running else 0.0))


@inlined
def enter(w, o, j, vehicle, const, state, obs):
    """Vehicle `vehicle`'s constants, entry state and observations into member j's rows, its
    largest |p| so far 0."""
    # by loops: a slice assignment compiles numba's shape-mismatch message (1.8 s cold)
    for r in range(N_CONST):
        w[_ix(o, W_CONST + r, j)] = const[r, vehicle]
    for r in range(N_STATE):
        w[_x(o, j, r)] = state[r, vehicle]
    for r in range(N_OBS):
        w[_ix(o, W_OBS + r, j)] = obs[r, vehicle]
    w[_ix(o, W_P0, j)], w[_ix(o, W_TOP, j)] = state[X_P, vehicle], 0.0


@block_kernel(fastmath={"contract"})
def _linear_kernel(
    first, stop, table, sample_dt, dt, traj, order, last_step, max_q_step, const, state, lock_floor, w, obs, max_roll_rate,
    history,
):  # fmt: skip
    """The vehicles order[b BLOCK : (b + 1) BLOCK] of the blocks b in [first, stop). state :
    (5, n) rows Re delta, Im delta, Re Omega, Im Omega, p at entry; w : (n_blocks N_WORK ROW,)
    the blocks' rows (W_*); history : (n, n_steps + 1, N_HIST) every step (columns H_*), or empty.
    (Contracting a * b + c into one rounding is the only licence taken with floating point.)"""
    keep = history.shape[0] == order.size
    for b in range(first, stop):
        o = b * N_WORK * ROW
        vs = order[b * BLOCK : min((b + 1) * BLOCK, order.size)]
        m = vs.size
        tr = np.empty(m, dtype=np.int64)
        for j in range(m):
            tr[j] = traj[vs[j]]
            enter(w, o, j, vs[j], const, state, obs)
            w[_ix(o, W_LAST, j)], w[_ix(o, W_MAX_Q, j)] = last_step[vs[j]], max_q_step[vs[j]]
        same, tilted = np.all(tr == tr[0]), block_tilted(w, o, m)
        lo_q, hi_q, n_steps = int(max_q_step[vs].min()), int(max_q_step[vs].max()), int(last_step[vs].max())
        _gather(w, o, table, tr, 0.0, sample_dt, m, W_END)
        for j in range(m):
            f = _column(w, o, j, W_END)
            _store(w, o, j, _coefficients(f, w, o, j), _observed(f, w, o, j))
        for k in range(n_steps + 1):
            # every vehicle on the same side of its max-q step: a constant `before` for the loop
            if k <= lo_q:
                for j in range(m):
                    _observe(w, o, j, k, True, lock_floor)
            elif k > hi_q:
                for j in range(m):
                    _observe(w, o, j, k, False, lock_floor)
            else:
                for j in range(m):
                    _observe(w, o, j, k, k <= w[_ix(o, W_MAX_Q, j)], lock_floor)
            if keep:
                for j in range(m):
                    row = history[vs[j], k]
                    row[H_P], row[H_BETA], row[H_ALPHA] = w[_x(o, j, X_P)], w[_x(o, j, X_DELTA_RE)], w[_x(o, j, X_DELTA_IM)]
                    row[H_PCR], row[H_LOAD] = w[_ix(o, W_NOW + E_PCR, j)], _load(w, o, j, k <= w[_ix(o, W_LAST, j)])
            if k == n_steps:
                break
            # a literal `tilted`: the block's loop compiled with or without the inertial terms
            if same:  # one trajectory: its conditions read once, the same for every vehicle
                mid, end = _at(table, tr[0], (k + 0.5) * dt, sample_dt), _at(table, tr[0], (k + 1.0) * dt, sample_dt)
                if tilted:
                    _advance_same(w, o, m, mid, end, dt, True)
                else:
                    _advance_same(w, o, m, mid, end, dt, False)
            else:
                _gather(w, o, table, tr, (k + 0.5) * dt, sample_dt, m, W_MID)
                _gather(w, o, table, tr, (k + 1.0) * dt, sample_dt, m, W_END)
                if tilted:
                    _advance_gathered(w, o, m, dt, True)
                else:
                    _advance_gathered(w, o, m, dt, False)
        for j in range(m):
            for r in range(N_OBS):
                obs[r, vs[j]] = w[_ix(o, W_OBS + r, j)]
            max_roll_rate[vs[j]] = w[_ix(o, W_TOP, j)]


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
    n_blocks = -(-n // BLOCK)
    run_blocks(_linear_kernel, n_blocks, flight_table(flight), flight.step_s, step_s, traj, order, last_step, max_q_step,
               vehicle_constants(vehicles), entry_rows(start, vehicles), lock_floor, np.empty(n_blocks * N_WORK * ROW),
               obs, top, history)  # fmt: skip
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
