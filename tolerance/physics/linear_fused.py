"""The linear-dynamic model's fused kernel: each vehicle's point-mass trajectory integrated in
its block alongside its angular motion and roll (tolerance.physics.linear), stored nowhere.

The stored path (linear.integrate_linear) integrates every trajectory first, builds the table
of flight conditions F_* and interpolates it linearly in time at each step's middle and end.
This kernel makes the same samples with the same functions (point_mass.step and
point_mass.sample, linear.flight_fields) and the same interpolation, holding per vehicle
only the four samples around the current time; so a vehicle's figures are those of the stored
path to the bit (tests/unit/test_linear_fused.py). (At the end of a stored batch's longest
trajectory that path interpolates its table's last interval at weight 1 where this kernel
takes the last sample: equal but for the rounding of lo + (hi - lo), none seen.)

Max q is not known ahead. Its step is that of the stored path (the 6-DOF's rule,
trajectory.FlightConditions.max_q_time_s: the parabola through the first highest sample of q and its
neighbours, rounded to the linear step): every step is observed as if it were before max q,
and the observations are copied aside after the step of the highest q so far. The trajectory
runs three samples ahead of the time, so that when a step is reached, whether it is the max-q
step of the highest sample so far is settled, and a later, higher sample can only move it later.
"""

from __future__ import annotations

import numpy as np

from tolerance.physics import observe, point_mass
from tolerance.physics.block_kernels import block_kernel, inlined, run_blocks
from tolerance.physics.linear import (
    BLOCK,
    ROW,
    F_Q,
    F_STIFF,
    N_FLIGHT,
    N_WORK,
    W_LAST,
    W_OBS,
    W_TOP,
    AngularState,
    LinearRun,
    _advance,
    _coefficients,
    _interpolate,
    _observe,
    _observed,
    _store,
    block_tilted,
    enter,
    entry_rows,
    vehicle_constants,
)
from tolerance.physics.linear_constants import flight_fields
from tolerance.physics.observe import N_OBS, RollResult, new_observations
from tolerance.physics.offset_frame import RollVehicles
from tolerance.physics.point_mass import ALIVE, END, MID, S_COEFFICIENTS, S_Q, S_V, indexer
from tolerance.physics.trajectory import PointMasses

# Rows of a block's trajectory state (flat argument, point_mass.flat_index): point_mass's rows,
# then the last valid sample; the first highest q of the valid samples, its sample, q at the
# samples before and after it (after: once made), q at the last sample, the peak of -C_m_alpha q;
# the max-q step of that sample once settled, the max-q step so far, and 1.0 where the current
# step is it (observe.keep_aside).
LAST, Q_TOP, I_TOP, Q_BEFORE, Q_AFTER, Q_LAST, STIFF, K_TOP, K_MAX, AT_TOP = range(point_mass.N_ROWS, point_mass.N_ROWS + 10)
# Then the samples held per vehicle, slots of N_FLIGHT rows (F_*): slot s holds sample base + s,
# base the sample at or before the current step's middle.
N_SLOTS = 4
SLOTS = AT_TOP + 1
NEWEST = SLOTS + (N_SLOTS - 1) * N_FLIGHT
# Then the linear model's rows (linear.W_*, from LINEAR), and the observations kept aside at the
# max-q step so far.
LINEAR = SLOTS + N_SLOTS * N_FLIGHT
ASIDE = LINEAR + N_WORK
N_TRAJ = ASIDE + N_OBS

_ix = indexer(ROW)


@inlined
def _fields(tw, o, m, at):
    """The flight conditions F_* of the block's sample `at` (point_mass rows MID or END, a
    literal: constant rows) into the newest slot."""
    for j in range(m):
        c = at + S_COEFFICIENTS
        f = flight_fields(tw[_ix(o, at + S_Q, j)], tw[_ix(o, at + S_V, j)], tw[_ix(o, c, j)], tw[_ix(o, c + 1, j)],
                          tw[_ix(o, c + 2, j)], tw[_ix(o, c + 3, j)], tw[_ix(o, c + 4, j)], tw[_ix(o, c + 5, j)])  # fmt: skip
        for r in range(N_FLIGHT):
            tw[_ix(o, NEWEST + r, j)] = f[r]


@inlined
def _make(tw, o, lo, m, i, again, drag, density, tables, nodes, cells, air, constants):
    """Sample i of the block's trajectories into the newest slot: the entry, the middle of a
    step (point_mass.step, which makes the step's end too) or its end; the last valid sample."""
    if i == 0:
        point_mass.sample(tw, o, lo, m, np.int64(ROW), np.int64(END), np.bool_(True), again, drag, density, tables, nodes, cells, air, constants)
        _fields(tw, o, m, END)
        return
    if i % 2 == 1:
        point_mass.step(tw, o, lo, m, np.int64(ROW), again, drag, density, tables, nodes, cells, air, constants)
        _fields(tw, o, m, MID)
    else:
        _fields(tw, o, m, END)
    for j in range(m):
        tw[_ix(o, LAST, j)] += tw[_ix(o, ALIVE, j)]


@inlined
def _track(tw, o, m, i):
    """Fold sample i, the newest, into the highest q of each vehicle's valid samples (the first
    highest, as FlightConditions.max_q_index), q around it and the peak of -C_m_alpha q."""
    for j in range(m):
        q, valid = tw[_ix(o, NEWEST + F_Q, j)], tw[_ix(o, LAST, j)] == i
        if valid & ((i == 0) | (q > tw[_ix(o, Q_TOP, j)])):
            tw[_ix(o, Q_BEFORE, j)] = q if i == 0 else tw[_ix(o, Q_LAST, j)]
            tw[_ix(o, Q_TOP, j)], tw[_ix(o, I_TOP, j)], tw[_ix(o, Q_AFTER, j)] = q, i, np.nan
        elif valid & (tw[_ix(o, I_TOP, j)] == i - 1):
            tw[_ix(o, Q_AFTER, j)] = q
        if valid:
            tw[_ix(o, Q_LAST, j)] = q
            tw[_ix(o, STIFF, j)] = max(tw[_ix(o, STIFF, j)], -tw[_ix(o, NEWEST + F_STIFF, j)])


@inlined
def last_step(last_sample, sample_dt, dt):
    """The last linear step of a trajectory whose last valid sample is last_sample (as
    linear.integrate_linear has it)."""
    return np.floor(last_sample * sample_dt / dt + 1e-9)


@inlined
def max_q_step(i, q0, q1, q2, last_sample, sample_dt, dt):
    """The max-q step of a trajectory whose first highest sample is i (q1), with q0, q2 at its
    neighbours (q0 = q1 for i = 0) and last valid sample last_sample: the vertex of their
    parabola rounded to the step, at most the last step, and the last step when i is the last
    sample (trajectory.FlightConditions.max_q_time_s and linear.integrate_linear)."""
    end = last_step(last_sample, sample_dt, dt)
    if i == last_sample:
        return end
    curvature = q0 - 2.0 * q1 + q2
    interior = (i > 0) & (curvature < 0.0)
    shift = 0.5 * (q0 - q2) / (curvature if interior else 1.0) if interior else 0.0
    return min(np.rint((i + shift) * sample_dt / dt), end)


@inlined
def _settle(tw, o, m, sample_dt, dt):
    """After a sample: the max-q step of each vehicle's highest sample so far once that is
    settled (its neighbour after it made, or it the last valid sample), else inf (K_TOP); and
    into its linear row W_LAST its last step once its trajectory has ended (else inf: one still
    flying runs at least three samples beyond the current step)."""
    for j in range(m):
        ended, last, i = tw[_ix(o, ALIVE, j)] == 0.0, tw[_ix(o, LAST, j)], tw[_ix(o, I_TOP, j)]
        q2 = tw[_ix(o, Q_AFTER, j)] if i < last else tw[_ix(o, Q_TOP, j)]
        step = max_q_step(i, tw[_ix(o, Q_BEFORE, j)], tw[_ix(o, Q_TOP, j)], q2, last if ended else np.inf, sample_dt, dt)
        tw[_ix(o, K_TOP, j)] = step if (i < last) | ended else np.inf
        tw[_ix(o + LINEAR * ROW, W_LAST, j)] = last_step(last, sample_dt, dt) if ended else np.inf


@inlined
def _shift(tw, o, m):
    """Slot s + 1 becomes slot s; the newest keeps its sample (repeated past the grid's end)."""
    for r in range(SLOTS, NEWEST):
        for j in range(m):
            tw[_ix(o, r, j)] = tw[_ix(o, r + N_FLIGHT, j)]


@inlined
def _between(tw, o, j, slot, w):
    """The flight conditions of vehicle j between the samples of slots slot and slot + 1, at
    weight w (linear._at's interpolation)."""
    a, b = SLOTS + slot * N_FLIGHT, SLOTS + (slot + 1) * N_FLIGHT
    return (
        _interpolate(tw[_ix(o, a, j)], tw[_ix(o, b, j)], w), _interpolate(tw[_ix(o, a + 1, j)], tw[_ix(o, b + 1, j)], w),
        _interpolate(tw[_ix(o, a + 2, j)], tw[_ix(o, b + 2, j)], w), _interpolate(tw[_ix(o, a + 3, j)], tw[_ix(o, b + 3, j)], w),
        _interpolate(tw[_ix(o, a + 4, j)], tw[_ix(o, b + 4, j)], w), _interpolate(tw[_ix(o, a + 5, j)], tw[_ix(o, b + 5, j)], w),
        _interpolate(tw[_ix(o, a + 6, j)], tw[_ix(o, b + 6, j)], w), _interpolate(tw[_ix(o, a + 7, j)], tw[_ix(o, b + 7, j)], w),
        _interpolate(tw[_ix(o, a + 8, j)], tw[_ix(o, b + 8, j)], w),
    )  # fmt: skip


@inlined
def _advance_between(tw, o, m, dt, w_mid, end_slot, w_end, tilted):
    """linear._advance for the block's first m vehicles: the middle of the step between slots 0
    and 1 at weight w_mid, its end between slots end_slot and end_slot + 1 at w_end."""
    for j in range(m):
        _advance(tw, o + LINEAR * ROW, j, _between(tw, o, j, 0, w_mid), _between(tw, o, j, end_slot, w_end), dt, tilted)


# Compiled without contraction, unlike linear._linear_kernel: a kernel's fastmath flags reach the
# functions it inlines, and the trajectory's (trajectory.py) must keep their own arithmetic for
# its samples to be those of the stored path; the linear model's helpers carry their own flags.
@block_kernel
def _fused_kernel(
    first, stop, h0, v0, gamma0, drag, density, tables, nodes, cells, air, constants, n_samples, dt, const, state,
    lock_floor, tw, obs, max_q, max_roll_rate, stiffness,
):  # fmt: skip
    """RK4 of each vehicle's point-mass trajectory (the arguments up to n_samples as
    PointMasses.arguments, sample step constants[point_mass.C_SAMPLE_STEP]) and of its angular motion and p (linear
    step dt; const, state as linear._linear_kernel takes them), vehicle i in block i // BLOCK,
    for the blocks [first, stop): into obs[:, i], its max-q step max_q[i], its largest |p|
    max_roll_rate[i] and the peak of -C_m_alpha q along its trajectory stiffness[i].
    tw : (n_blocks * N_TRAJ * ROW,) the blocks' trajectories."""
    sample_dt = constants[point_mass.C_SAMPLE_STEP]
    for b in range(first, stop):
        o, lo = b * N_TRAJ * ROW, b * BLOCK
        m = min(BLOCK, h0.size - lo)
        ol = o + LINEAR * ROW  # the linear model's rows
        again = np.empty(BLOCK, dtype=np.int64)
        for j in range(m):
            enter(tw, ol, j, lo + j, const, state, obs)
            tw[_ix(ol, W_LAST, j)] = 0.0
            tw[_ix(o, LAST, j)], tw[_ix(o, STIFF, j)], tw[_ix(o, K_MAX, j)] = 0.0, -np.inf, 0.0
        point_mass.start(tw, o, lo, m, np.int64(ROW), h0, v0, gamma0)
        made = 0  # samples made: slots hold samples made - N_SLOTS .. made - 1
        for i in range(N_SLOTS):
            _shift(tw, o, m)
            _make(tw, o, lo, m, i, again, drag, density, tables, nodes, cells, air, constants)
            _track(tw, o, m, i)
            _settle(tw, o, m, sample_dt, dt)
            made += 1
        for j in range(m):
            f = _between(tw, o, j, 0, 0.0)
            _store(tw, ol, j, _coefficients(f, tw, ol, j), _observed(f, tw, ol, j))
        k, tilted = 0, block_tilted(tw, ol, m)
        while True:
            x_mid, x_end = (k + 0.5) * dt / sample_dt, (k + 1.0) * dt / sample_dt
            while made - N_SLOTS < int(x_mid):  # the next sample: slot 0 is the one at or before the middle
                _shift(tw, o, m)
                if made < n_samples:
                    _make(tw, o, lo, m, made, again, drag, density, tables, nodes, cells, air, constants)
                    _track(tw, o, m, made)
                else:  # the grid's end: the trajectories stop there
                    for j in range(m):
                        tw[_ix(o, ALIVE, j)] = 0.0
                _settle(tw, o, m, sample_dt, dt)
                made += 1
            for j in range(m):
                _observe(tw, ol, j, k, True, lock_floor)
            for j in range(m):
                at_top = tw[_ix(o, K_TOP, j)] == k
                if at_top:
                    tw[_ix(o, K_MAX, j)] = k
                tw[_ix(o, AT_TOP, j)] = 1.0 if at_top else 0.0
            observe.keep_aside(tw, o, m, np.int64(ROW), np.int64(AT_TOP), np.int64(LINEAR + W_OBS), np.int64(ASIDE))
            running = 0
            for j in range(m):  # apart: a count in a loop above keeps it from vectorising
                running += k < tw[_ix(ol, W_LAST, j)]
            if running == 0:
                break
            base = made - N_SLOTS
            w_mid, end_slot = x_mid - base, int(x_end) - base
            # literal slots and `tilted`: constant rows, and the loop with or without the inertial terms
            if end_slot == 0:
                if tilted:
                    _advance_between(tw, o, m, dt, w_mid, 0, x_end - base, True)
                else:
                    _advance_between(tw, o, m, dt, w_mid, 0, x_end - base, False)
            elif tilted:
                _advance_between(tw, o, m, dt, w_mid, 1, x_end - (base + 1), True)
            else:
                _advance_between(tw, o, m, dt, w_mid, 1, x_end - (base + 1), False)
            k += 1
        for j in range(m):
            for r in range(N_OBS):
                obs[r, lo + j] = tw[_ix(ol, W_OBS + r, j)] if r == observe.MAX_GN else tw[_ix(o, ASIDE + r, j)]
            max_q[lo + j], max_roll_rate[lo + j] = tw[_ix(o, K_MAX, j)], tw[_ix(ol, W_TOP, j)]
            stiffness[lo + j] = tw[_ix(o, STIFF, j)]


def integrate_linear_fused(entries: PointMasses, vehicles: RollVehicles, start: AngularState, step_s: float,
                           lock_floor: float) -> tuple[LinearRun, np.ndarray]:  # fmt: skip
    """linear.integrate_linear for vehicles that each fly their own point-mass trajectory,
    entry i for vehicle i (vehicles.traj unused), integrated alongside without being stored;
    also the peak of -C_m_alpha q along each trajectory (n,) (linear.peak_stiffness). The
    linear step is at most twice the trajectory's (the samples a step reads are two slots)."""
    if step_s > 2.0 * entries.step_s:
        raise ValueError(f"the fused kernel takes linear steps of at most {2.0 * entries.step_s} s, not {step_s}")
    n = entries.n
    obs, max_q = new_observations(n), np.zeros(n, dtype=np.int64)
    top, stiffness = np.zeros(n), np.zeros(n)
    n_blocks = -(-n // BLOCK)
    run_blocks(_fused_kernel, n_blocks, *entries.arguments, entries.n_samples, step_s, vehicle_constants(vehicles),
               entry_rows(start, vehicles), lock_floor, np.empty(n_blocks * N_TRAJ * ROW), obs, max_q, top,
               stiffness)  # fmt: skip
    return LinearRun(RollResult.from_observations(obs, step_s, max_q), top, None), stiffness
