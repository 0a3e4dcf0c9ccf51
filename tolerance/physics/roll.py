"""The analytical roll response program (Eqs. 21-22): p(t) of a batch of vehicles on their
point-mass trajectories, the rolling trim following p quasi-statically.

Only p is integrated, by RK4 with the roll step, on flight conditions sampled at half that
step. Two compiled kernels walk blocks of vehicles with the time loop outside and the vehicles
inside, so that the inner loops run across the block in SIMD and blocks spread over the cores:

- `integrate_roll` on stored flight conditions (rows of FlightConditions): vehicles ordered by
  max-q step and trajectory, each reading its own row; a block that shares one trajectory and
  its mass properties computes p_cr, mu and the damping once per sample (`same`).
- `roll_fused.integrate_roll_fused` integrates each vehicle's own point-mass trajectory in its
  block, alongside p (point_mass.step), so that a batch of distinct trajectories stores none of
  them, with the functions of this module.

Both make the same steps with the same functions, so a vehicle's figures do not depend on the
kernel, to the bit (the rows of their blocks and the terms in them: tolerance.physics.roll_terms).
Besides p they keep, per vehicle, the figures the classifier needs, so that a large batch never
stores histories.

The loops over vehicles vectorise by the rules of docs/batched-kernels.md ("What numba needs
to vectorise these loops"): a block's state is a flat argument indexed by `flat_index`, loops
store `if c: a[i] = x`, count nothing into an int and touch few rows (hence the loops apart and
the slot numbers passed as literals).
"""

from __future__ import annotations

import numpy as np

from tolerance.physics.block_kernels import block_kernel, inlined, run_blocks
from tolerance.physics.observe import N_OBS, RollResult, new_observations, observe_step
from tolerance.physics.offset_frame import (  # fmt: skip
    P0, Q_IM, Q_RE, ROLL_DJ, ROLL_XY, ROLL_XZ, ROLL_YZ, TILT_Y, TILT_Z, TILTED, WEIGHT, RollVehicles,
)
from tolerance.physics.roll_terms import (  # fmt: skip
    ACCEL, ALPHA0, BETA0, BLOCK, LAST, LAST_STEP, N_STORED, N_TERMS, OBSERVED, P, ROW, STEPPED, TERMS, TRAJ,
    _flight_terms_of, _ix, _set_own_terms, _set_shared_terms, _set_terms, _shared_terms, _start, _terms_of,
)
from tolerance.physics.trajectory import FlightConditions
from tolerance.physics.trim import inertial_roll_acceleration, lateral_load_factor, rolling_trim_alpha, rolling_trim_tilted


@inlined
def _rate(work, o, j, s, p, tilted, shared):
    """p_dot at sample slot s (Eq. 15 in the compact form, Eq. 21), plus roll damping and torque; with
    `tilted` (a constant where called) the trim of the real two-axis system and the inertial
    roll torque (Eqs. I6-I7). shared: the slot's shared terms (_terms_of)."""
    row = TERMS + s * N_TERMS
    per_pcr, mu, damp, torque, _, _ = _terms_of(work, o, j, s, shared)
    lam = p * per_pcr
    if not tilted:
        alpha_t = rolling_trim_alpha(work[_ix(o, row + ALPHA0, j)], work[_ix(o, row + BETA0, j)], lam, mu)
        return work[_ix(o, row + ACCEL, j)] * alpha_t + damp * p + torque
    beta_t, alpha_t = _tilted_trim(work, o, j, row, lam, mu)
    inertial = inertial_roll_acceleration(p, alpha_t, beta_t, work[_ix(o, ROLL_XY, j)], work[_ix(o, ROLL_XZ, j)],
                                          work[_ix(o, ROLL_DJ, j)], work[_ix(o, ROLL_YZ, j)])  # fmt: skip
    return work[_ix(o, row + ACCEL, j)] * alpha_t + damp * p + torque + inertial


@inlined
def _tilted_trim(work, o, j, row, lam, mu):
    """(beta_T, alpha_T) of vehicle j at the sample of `row` (Eq. I6)."""
    return rolling_trim_tilted(work[_ix(o, row + ALPHA0, j)], work[_ix(o, row + BETA0, j)], lam, mu,
                               work[_ix(o, TILT_Y, j)], work[_ix(o, TILT_Z, j)], work[_ix(o, Q_RE, j)], work[_ix(o, Q_IM, j)])  # fmt: skip


@inlined
def start_slot(k):
    """The slot of step k's start (0 or 2; its end the other, its middle 1)."""
    return 0 if k % 2 == 0 else 2


@inlined
def _observe(work, o, j, k, before, active, lock_floor, tilted, start, shared):
    """Fold step k (its start in slot `start`, its shared terms `shared`: _terms_of) of vehicle j
    into its rows OBSERVED; a vehicle past its last step (active False) adds no load factor (g_N
    of Eq. 22, of the tilted trim where `tilted`)."""
    p, row = work[_ix(o, P, j)], TERMS + start * N_TERMS
    per_pcr, mu, _, _, load, pcr = _terms_of(work, o, j, start, shared)
    lam = p * per_pcr
    gn = lateral_load_factor(work[_ix(o, row + ALPHA0, j)], work[_ix(o, row + BETA0, j)], lam, mu, load, 1.0, 1.0, 1.0)
    if tilted:  # an untilted vehicle of the block keeps Eq. 22's rounding
        beta_t, alpha_t = _tilted_trim(work, o, j, row, lam, mu)
        tilted_gn = load * np.sqrt(alpha_t * alpha_t + beta_t * beta_t)
        gn = tilted_gn if work[_ix(o, TILTED, j)] > 0.0 else gn
    observe_step(work, (o + OBSERVED * ROW + j, ROW), k, before, p, work[_ix(o, P0, j)], pcr,
                 gn if active else 0.0, lock_floor)  # fmt: skip


@inlined
def _step(work, o, j, dt, tilted, start, at_start, at_middle, at_end):
    """p after one RK4 step from slot `start` through slot 1 (middle) to the other (end), the
    slots' shared terms at_start .. at_end (_terms_of)."""
    x = work[_ix(o, P, j)]
    k1 = _rate(work, o, j, start, x, tilted, at_start)
    k2 = _rate(work, o, j, 1, x + 0.5 * dt * k1, tilted, at_middle)
    k3 = _rate(work, o, j, 1, x + 0.5 * dt * k2, tilted, at_middle)
    k4 = _rate(work, o, j, 2 - start, x + dt * k3, tilted, at_end)
    return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@inlined
def _observe_and_step(work, o, m, k, max_q_step, lock_floor, dt, stored, tilted, same):
    """Step k of the block's first m vehicles: observed, then p stepped where the run goes on
    (stored: k before the vehicle's last step; fused: its samples reach 2k + 2). `stored`,
    `tilted` and `same` (the block shares its terms: _set_shared_terms) constants where called:
    the block's loops compiled for them, and for each start slot (a constant: constant rows)."""
    if start_slot(k) == 0:
        _observe_and_step_from(work, o, m, k, max_q_step, lock_floor, dt, stored, tilted, same, 0)
    else:
        _observe_and_step_from(work, o, m, k, max_q_step, lock_floor, dt, stored, tilted, same, 2)


@inlined
def _observe_and_step_from(work, o, m, k, max_q_step, lock_floor, dt, stored, tilted, same, start):
    """_observe_and_step with the step's start in slot `start`; where the block shares its terms,
    member 0's read once for its loops."""
    if same:
        shared = (_shared_terms(work, o, 0, start), _shared_terms(work, o, 0, 1), _shared_terms(work, o, 0, 2 - start))
        _observe_and_step_with(work, o, m, k, max_q_step, lock_floor, dt, stored, tilted, start, *shared)
    else:
        _observe_and_step_with(work, o, m, k, max_q_step, lock_floor, dt, stored, tilted, start, None, None, None)


@inlined
def _observe_and_step_with(work, o, m, k, max_q_step, lock_floor, dt, stored, tilted, start, at_start, at_middle, at_end):
    """_observe_and_step_from with the slots' shared terms (_terms_of)."""
    if k <= max_q_step:  # a constant of each observing loop (else its stores are masked ones)
        _observe_all(work, o, m, k, True, lock_floor, stored, tilted, start, at_start)
    else:
        _observe_all(work, o, m, k, False, lock_floor, stored, tilted, start, at_start)
    for j in range(m):  # every vehicle stepped, kept apart: under the condition, the step's loads would be masked ones
        work[_ix(o, STEPPED, j)] = _step(work, o, j, dt, tilted, start, at_start, at_middle, at_end)
    for j in range(m):
        if (k < work[_ix(o, LAST_STEP, j)]) if stored else (work[_ix(o, LAST, j)] >= 2 * k + 2):
            work[_ix(o, P, j)] = work[_ix(o, STEPPED, j)]


@inlined
def _observe_all(work, o, m, k, before, lock_floor, stored, tilted, start, at_start):
    """_observe for the block's first m vehicles."""
    for j in range(m):
        active = k <= work[_ix(o, LAST_STEP, j)] if stored else work[_ix(o, LAST, j)] >= 2 * k
        _observe(work, o, j, k, before, active, lock_floor, tilted, start, at_start)


@inlined
def _tilted(work, o, m):
    """Whether any of the block's first m vehicles has a tilt or unequal inertias (row TILTED)."""
    tilted = False
    for j in range(m):
        tilted |= work[_ix(o, TILTED, j)] > 0.0
    return tilted


@inlined
def _stored_sample(work, o, m, i, s, same, g, q, rho, v, ca, cna, cma, cmq, clp, cl0):
    """The roll equation's terms of a block's vehicles at stored sample i into slot s; `same`:
    they share trajectory g and their mass properties, so its terms are computed once."""
    if same:  # the shared terms into member 0's rows only (_terms_of)
        terms = _flight_terms_of(work, o, 0, q[g, i], rho[g, i], v[g, i], cna[g, i], cma[g, i], cmq[g, i], clp[g, i], cl0[g, i])
        _set_shared_terms(work, o, 0, s, terms, q[g, i])
        for j in range(m):
            _set_own_terms(work, o, j, s, terms, ca[g, i])
    else:
        for j in range(m):
            t = int(work[_ix(o, TRAJ, j)])
            terms = _flight_terms_of(work, o, j, q[t, i], rho[t, i], v[t, i], cna[t, i], cma[t, i], cmq[t, i], clp[t, i],
                                     cl0[t, i])  # fmt: skip
            _set_terms(work, o, j, s, terms, q[t, i], ca[t, i])


@block_kernel
def _stored_kernel(
    first, stop, q, rho, v, ca, cna, cma, cmq, clp, cl0, last_step, max_q_step, dt, traj, order, block_lo, block_hi,
    block_same, per_vehicle, lock_floor, fresh, work, obs, history,
):  # fmt: skip
    """RK4 of p on stored flight conditions (rows traj[i] of q .. cl0) for the vehicles of
    blocks [first, stop), into obs[:, i] and, when history has a row per vehicle,
    history[i, k] = p at step k.

    Blocks order[block_lo[b]:block_hi[b]] share one max-q step; `block_same` marks those
    that also share one trajectory and mass properties. A vehicle past its trajectory's last
    step keeps p and adds no load factor: its figures through max q are complete, max q being
    at or before its last step. work : (n_blocks * N_STORED * ROW,) the blocks' rows."""
    keep = history.shape[0] == obs.shape[1]
    for b in range(first, stop):
        o = b * N_STORED * ROW
        members = np.empty(BLOCK, dtype=np.int64)
        m = block_hi[b] - block_lo[b]
        n_steps = 0
        for j in range(m):
            members[j] = order[block_lo[b] + j]
            n_steps = max(n_steps, last_step[traj[members[j]]])
        _start(work, o, m, members, per_vehicle, fresh)
        for j in range(m):
            work[_ix(o, TRAJ, j)], work[_ix(o, LAST_STEP, j)] = traj[members[j]], last_step[traj[members[j]]]
        g, mq, tilted, same = traj[members[0]], max_q_step[traj[members[0]]], _tilted(work, o, m), block_same[b] > 0
        for k in range(n_steps + 1):
            for s in range(0 if k == 0 else 1, 3 if k < n_steps else 1):
                flight = (q, rho, v, ca, cna, cma, cmq, clp, cl0)
                if s == 0:  # a slot number the compiler sees as a constant (see _sample)
                    _stored_sample(work, o, m, 2 * k, 0, same, g, *flight)
                elif s == 1:
                    _stored_sample(work, o, m, 2 * k + 1, 1, same, g, *flight)
                elif start_slot(k) == 0:  # the step's end
                    _stored_sample(work, o, m, 2 * k + 2, 2, same, g, *flight)
                else:
                    _stored_sample(work, o, m, 2 * k + 2, 0, same, g, *flight)
            if keep:
                for j in range(m):
                    history[members[j], k] = work[_ix(o, P, j)]
            if tilted and same:  # literal flags: the block's loops compiled for each
                _observe_and_step(work, o, m, k, mq, lock_floor, dt, True, True, True)
            elif tilted:
                _observe_and_step(work, o, m, k, mq, lock_floor, dt, True, True, False)
            elif same:
                _observe_and_step(work, o, m, k, mq, lock_floor, dt, True, False, True)
            else:
                _observe_and_step(work, o, m, k, mq, lock_floor, dt, True, False, False)
        for r in range(N_OBS):
            for j in range(m):
                obs[r, members[j]] = work[_ix(o, OBSERVED + r, j)]


def _blocks(traj: np.ndarray, max_q_step: np.ndarray, per_vehicle: np.ndarray):
    """Vehicles ordered by their trajectory's max-q step, the trajectory and the mass
    properties (rows MASS .. WEIGHT), cut into blocks of at most BLOCK that share one max-q
    step; `same` marks blocks whose vehicles also share one trajectory and mass properties."""
    keys = np.vstack([traj, per_vehicle[: WEIGHT + 1]])
    if (keys == keys[:, :1]).all():  # one trajectory, one set of mass properties: lexsort's order
        order = np.arange(traj.size)
    else:
        order = np.lexsort((*per_vehicle[WEIGHT::-1], traj, max_q_step[traj]))
    key = max_q_step[traj[order]]
    starts = np.concatenate([[0], np.flatnonzero(np.diff(key)) + 1])
    stops = np.append(starts[1:], traj.size)
    lo = np.concatenate([np.arange(a, b, BLOCK) for a, b in zip(starts, stops)])
    hi = np.minimum(lo + BLOCK, np.repeat(stops, [len(range(a, b, BLOCK)) for a, b in zip(starts, stops)]))
    props = keys[:, order]
    # how many times the properties change along the order, to each vehicle: a block shares them
    # where none changes inside it (a flag per block, as an int)
    changes = np.concatenate([[0], np.cumsum(np.any(props[:, 1:] != props[:, :-1], axis=0))])
    same = (changes[hi - 1] == changes[lo]).astype(np.int64)
    return order, lo, hi, same


def integrate_roll(
    flight: FlightConditions, vehicles: RollVehicles, lock_floor: float, keep_history: bool = False
) -> RollResult:
    """Integrate p(t) for every vehicle (Eq. 21) by RK4 with twice the flight-conditions step.

    flight : sampled every step_s / 2 of the roll step; vehicles.traj indexes its rows."""
    dt = 2.0 * flight.step_s
    last_step = flight.last // 2
    max_q_step = np.minimum((flight.max_q_index() + 1) // 2, last_step)
    traj = np.ascontiguousarray(vehicles.traj, dtype=np.int64)
    n = traj.size
    history = np.zeros((n, int(last_step.max()) + 1) if keep_history else (0, 0))
    per_vehicle = vehicles.per_vehicle()
    order, lo, hi, same = _blocks(traj, max_q_step, per_vehicle)
    obs = new_observations(n)
    run_blocks(
        _stored_kernel, lo.size, flight.q_psf, flight.rho_slug_ft3, flight.v_ft_s, flight.ca, flight.cna, flight.cma,
        flight.cmq, flight.clp, flight.cl0, last_step, max_q_step, dt, traj, order, lo, hi, same, per_vehicle, lock_floor,
        new_observations(1)[:, 0], np.empty(lo.size * N_STORED * ROW), obs, history,
    )  # fmt: skip
    return RollResult.from_observations(obs, dt, max_q_step[traj], history if keep_history else None)
