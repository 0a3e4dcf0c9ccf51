"""The analytical roll response program (Eqs. 21-22): p(t) of a batch of vehicles on their
point-mass trajectories, the rolling trim following p quasi-statically.

Only p is integrated, by RK4 with the roll step, on flight conditions sampled at half that
step. Two compiled kernels walk blocks of vehicles with the time loop outside and the vehicles
inside, so that the inner loops run across the block in SIMD and blocks spread over the cores:

- `integrate_roll` on stored flight conditions (rows of FlightConditions): vehicles ordered by
  max-q step and trajectory, each reading its own row; a block that shares one trajectory and
  its mass properties computes p_cr, mu and the damping once per sample (`same`).
- `integrate_roll_fused` integrates each vehicle's own point-mass trajectory in its block,
  alongside p (point_mass.step), so that a batch of distinct trajectories stores none of
  them. Its max q is not known in advance: the figures "through max q" are copied aside at
  each new highest q.

Both make the same steps with the same functions, so a vehicle's figures do not depend on the
kernel, to the bit. Besides p they keep, per vehicle, the figures the classifier needs, so that
a large batch never stores histories.

numba vectorises a loop over vehicles only when the compiler can tell its arrays apart, which
these kernels (and trajectory._kernel) arrange by rules that each cost a factor of 2 to 5 when
broken: a block's state is a flat argument indexed by `flat_index` (unsigned, so no test for
negative indices; constant distances between rows), or a small array of fixed shape made in
the block (observations); the kernels' arguments are marked as aliasing none
(tolerance.physics.block_kernels); a loop stores `if c: a[i] = x`, never
`a[i] = x if c else a[i]`, counts nothing into an int, and touches few rows (hence the loops
apart and the slot number passed as a literal).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tolerance.physics import observe
from tolerance.physics.block_kernels import block_kernel, inlined, ir_inlined, run_blocks
from tolerance.physics.observe import N_OBS, RollResult, new_observations, observe_step
from tolerance.physics import point_mass
from tolerance.physics.point_mass import C_SAMPLE_STEP, END, MID, S_COEFFICIENTS, S_Q, S_RHO, S_V, flat_index
from tolerance.physics.trajectory import FlightConditions, PointMasses
from tolerance.physics.trim import (
    critical_roll_rate,
    damping_ratio,
    inertial_roll_acceleration,
    lateral_load_factor,
    nonrolling_trim_alpha,
    nonrolling_trim_beta,
    roll_acceleration,
    roll_damping_rate,
    roll_torque_acceleration,
    rolling_trim_alpha,
    rolling_trim_tilted,
)

BLOCK = 256
# Rows of a block's work array (n_rows, BLOCK). Per-vehicle constants first (the rows of
# RollVehicles.per_vehicle, then the factors of Eqs. 11-22 that depend on the vehicle alone),
# then p, then the roll equation's terms at three samples (a step's start, middle and end);
# the fused kernel adds its trajectories' state.
MASS, AREA, LENGTH, INERTIA, ROLL_INERTIA, WEIGHT, OFFSET, CM0, CN0, P0 = range(10)
# then the factors of a tilt and unequal inertias (Eqs. I6-I7): I_xy, I_xz, I_yz, (I_y - I_z) / 2
# over I - I_x, and I_xy, I_xz, I_y - I_z, I_yz over I_x; TILTED 1.0 where any is not 0.
TILT_Y, TILT_Z, Q_RE, Q_IM, ROLL_XY, ROLL_XZ, ROLL_DJ, ROLL_YZ, TILTED = range(10, 19)
N_VEHICLE = 19
# p_cr per sqrt(-C_m_alpha q) (Eq. 18); mu per C_N_alpha and per C_mq at rho = -C_m_alpha
# (Eq. 17); roll damping per C_lp q / V; roll acceleration per C_N_alpha q alpha_T dY (Eq. 21);
# g_N per C_N_alpha q |delta_T| (Eq. 22); roll acceleration per C_l0 q (Eq. 21's roll torque);
# dY / d (Eq. 12)
K_PCR, K_MU_CNA, K_MU_CMQ, K_DAMP, K_ACCEL, K_LOAD, K_TORQUE, OFFSET_D = range(N_VEHICLE, N_VEHICLE + 8)
P = OFFSET_D + 1
TRAJ, LAST_STEP = P + 1, P + 2  # stored: the row of the flight conditions and its last step
# Terms at one sample: p_cr, 1 / p_cr, mu, alpha_0, beta_0, roll damping rate, roll
# acceleration per unit alpha_T, g_N per unit |delta_T|, q, the roll torque's acceleration.
PCR, PER_PCR, MU, ALPHA0, BETA0, DAMP, ACCEL, LOAD, QBAR, TORQUE = range(10)
N_TERMS = 10
TERMS = LAST_STEP + 1  # row TERMS + s * N_TERMS + term: sample slot s = 0, 1, 2
N_STORED = TERMS + 3 * N_TERMS
# Fused: its trajectories' rows (point_mass, from row PM); the last valid sample, highest q so
# far and the step it belongs to, the step whose figures are kept aside (the max-q step), whether
# to keep them.
PM = N_STORED
LAST, Q_TOP, K_TOP, K_MAX, ASIDE = range(PM + point_mass.N_ROWS, PM + point_mass.N_ROWS + 5)
N_FUSED = ASIDE + 1


@dataclass(frozen=True)
class RollVehicles:
    """n vehicles in the frame of their c.g. offset (offset along +Y).

    traj : (n,) int, row of the FlightConditions each flies; the rest (n,) float:
    mass_slug, area_ft2, length_ft (d), inertia_slug_ft2 (I, the mean transverse inertia
    (I_y + I_z) / 2), roll_inertia_slug_ft2 (I_x), weight_lb, offset_ft (|c.g. offset| >= 0),
    cm0, cn0 (offset frame), p0_rad_s; and in the offset frame (tolerance.physics.inertia.
    offset_frame_inertia), 0 for the paper's vehicle: half_difference_slug_ft2 ((I_y - I_z) / 2),
    product_yz_slug_ft2, product_xy_slug_ft2, product_xz_slug_ft2 (I_yz = sum(m y z) etc.)."""

    traj: np.ndarray
    mass_slug: np.ndarray
    area_ft2: np.ndarray
    length_ft: np.ndarray
    inertia_slug_ft2: np.ndarray
    roll_inertia_slug_ft2: np.ndarray
    weight_lb: np.ndarray
    offset_ft: np.ndarray
    cm0: np.ndarray
    cn0: np.ndarray
    p0_rad_s: np.ndarray
    half_difference_slug_ft2: np.ndarray | float = 0.0
    product_yz_slug_ft2: np.ndarray | float = 0.0
    product_xy_slug_ft2: np.ndarray | float = 0.0
    product_xz_slug_ft2: np.ndarray | float = 0.0

    def per_vehicle(self) -> np.ndarray:
        """(N_VEHICLE, n): the rows MASS .. TILTED of the kernels."""
        fields = ("mass_slug", "area_ft2", "length_ft", "inertia_slug_ft2", "roll_inertia_slug_ft2", "weight_lb",
                  "offset_ft", "cm0", "cn0", "p0_rad_s")  # fmt: skip
        n = self.traj.size
        rows = [np.broadcast_to(np.asarray(getattr(self, f), dtype=float), (n,)) for f in fields]
        lateral, roll = rows[INERTIA] - rows[ROLL_INERTIA], rows[ROLL_INERTIA]
        pxy, pxz, pyz, half = (np.broadcast_to(np.asarray(a, dtype=float), (n,)) for a in (
            self.product_xy_slug_ft2, self.product_xz_slug_ft2, self.product_yz_slug_ft2, self.half_difference_slug_ft2))  # fmt: skip
        tilted = (pxy != 0.0) | (pxz != 0.0) | (pyz != 0.0) | (half != 0.0)
        rows += [pxy / lateral, pxz / lateral, pyz / lateral, half / lateral, pxy / roll, pxz / roll, 2.0 * half / roll,
                 pyz / roll, tilted.astype(float)]  # fmt: skip
        return np.stack(rows)


def turn_about_x(y, z, angle):
    """The (y, z) components of a vector in axes turned by `angle` about X (from +Y toward +Z)."""
    c, s = np.cos(angle), np.sin(angle)
    return c * y + s * z, -s * y + c * z


def rotate_to_offset_frame(dy, dz, cm0, cn0):
    """Rotate about X so the c.g. offset lies along +Y (the paper: 'a simple rotation of the
    axes'). The trim-moment vector (C_m0 about Y, C_n0 about Z) turns with it.
    Returns (|offset|, C_m0', C_n0'), arrays of the broadcast shape."""
    dy, dz, cm0, cn0 = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (dy, dz, cm0, cn0)))
    return (np.hypot(dy, dz), *turn_about_x(cm0, cn0, np.arctan2(dz, dy)))


@ir_inlined
def _ix(o, row, j):
    return flat_index(o, row, j, BLOCK)


@inlined
def _vehicle_factors(mass, area, d, inertia, roll_inertia, weight):
    """The factors of the equations that depend on the vehicle alone (rows K_PCR .. K_TORQUE):
    each equation is a product of these and of powers of the flight conditions, so that a
    sample costs few divisions."""
    return (
        critical_roll_rate(-1.0, 1.0, area, d, inertia, roll_inertia),
        damping_ratio(1.0, 1.0, 0.0, -1.0, area, d, mass, inertia, roll_inertia),
        damping_ratio(1.0, 0.0, 1.0, -1.0, area, d, mass, inertia, roll_inertia),
        roll_damping_rate(1.0, d, 1.0, 1.0, area, roll_inertia),
        roll_acceleration(1.0, 1.0, 1.0, 1.0, area, roll_inertia),
        lateral_load_factor(1.0, 0.0, 0.0, 0.0, 1.0, 1.0, area, weight),
        roll_torque_acceleration(1.0, 1.0, area, d, roll_inertia),
    )


@inlined
def _flight_terms(q, rho, v, cna, cma, cmq, clp, cl0, k_pcr, k_mu_cna, k_mu_cmq, k_damp, k_accel, k_load, k_torque):
    """Terms of one vehicle at one sample that do not depend on its asymmetry: p_cr, 1 / p_cr,
    mu (Eqs. 17-18), the roll damping rate, the roll acceleration per unit alpha_T and unit dY
    (Eq. 21), g_N per unit |delta_T| (Eq. 22), 1 / C_m_alpha (Eqs. 11-12) and the roll torque's
    acceleration (Eq. 21)."""
    per_cma = 1.0 / cma
    pcr = critical_roll_rate(cma, q, 1.0, 1.0, 1.0, 0.0) * k_pcr
    mu = np.sqrt(-rho * per_cma) * (cna * k_mu_cna + cmq * k_mu_cmq)  # Eq. 17: sqrt(rho / -C_m_alpha) times a sum
    return (pcr, 1.0 / pcr, mu, clp * (0.5 * rho * v) * k_damp, cna * q * k_accel, cna * q * k_load, per_cma,  # q / V = rho V / 2
            cl0 * q * k_torque)  # fmt: skip


@inlined
def _flight_terms_of(work, o, j, q, rho, v, cna, cma, cmq, clp, cl0):
    return _flight_terms(q, rho, v, cna, cma, cmq, clp, cl0, work[_ix(o, K_PCR, j)], work[_ix(o, K_MU_CNA, j)],
                         work[_ix(o, K_MU_CMQ, j)], work[_ix(o, K_DAMP, j)], work[_ix(o, K_ACCEL, j)], work[_ix(o, K_LOAD, j)],
                         work[_ix(o, K_TORQUE, j)])  # fmt: skip


@inlined
def _set_terms(work, o, j, s, flight_terms, q, ca):
    """Store the terms of vehicle j at sample slot s, from its `_flight_terms`: alpha_0 and
    beta_0 (Eqs. 11-12, each C_m_alpha times a sum) and the roll acceleration (times dY)."""
    row = TERMS + s * N_TERMS
    pcr, per_pcr, mu, damp, accel, load, per_cma, torque = flight_terms
    work[_ix(o, row + PCR, j)], work[_ix(o, row + PER_PCR, j)], work[_ix(o, row + MU, j)] = pcr, per_pcr, mu
    work[_ix(o, row + DAMP, j)], work[_ix(o, row + ACCEL, j)], work[_ix(o, row + LOAD, j)] = damp, accel * work[_ix(o, OFFSET, j)], load
    work[_ix(o, row + ALPHA0, j)] = nonrolling_trim_alpha(work[_ix(o, CM0, j)], 1.0) * per_cma
    work[_ix(o, row + BETA0, j)] = nonrolling_trim_beta(work[_ix(o, CN0, j)], ca, work[_ix(o, OFFSET_D, j)], 1.0, 1.0) * per_cma
    work[_ix(o, row + QBAR, j)], work[_ix(o, row + TORQUE, j)] = q, torque


@inlined
def _rate(work, o, j, s, p, tilted):
    """p_dot at sample slot s (Eq. 15 in the compact form, Eq. 21), plus roll damping and torque; with
    `tilted` (a constant where called) the trim of the real two-axis system and the inertial
    roll torque (Eqs. I6-I7)."""
    row = TERMS + s * N_TERMS
    lam = p * work[_ix(o, row + PER_PCR, j)]
    if not tilted:
        alpha_t = rolling_trim_alpha(work[_ix(o, row + ALPHA0, j)], work[_ix(o, row + BETA0, j)], lam, work[_ix(o, row + MU, j)])
        return work[_ix(o, row + ACCEL, j)] * alpha_t + work[_ix(o, row + DAMP, j)] * p + work[_ix(o, row + TORQUE, j)]
    beta_t, alpha_t = _tilted_trim(work, o, j, row, lam)
    inertial = inertial_roll_acceleration(p, alpha_t, beta_t, work[_ix(o, ROLL_XY, j)], work[_ix(o, ROLL_XZ, j)],
                                          work[_ix(o, ROLL_DJ, j)], work[_ix(o, ROLL_YZ, j)])  # fmt: skip
    return work[_ix(o, row + ACCEL, j)] * alpha_t + work[_ix(o, row + DAMP, j)] * p + work[_ix(o, row + TORQUE, j)] + inertial


@inlined
def _tilted_trim(work, o, j, row, lam):
    """(beta_T, alpha_T) of vehicle j at the sample of `row` (Eq. I6)."""
    return rolling_trim_tilted(work[_ix(o, row + ALPHA0, j)], work[_ix(o, row + BETA0, j)], lam, work[_ix(o, row + MU, j)],
                               work[_ix(o, TILT_Y, j)], work[_ix(o, TILT_Z, j)], work[_ix(o, Q_RE, j)], work[_ix(o, Q_IM, j)])  # fmt: skip


@inlined
def _observe(work, o, j, k, max_q_step, active, ob, lock_floor, tilted):
    """Fold step k (sample slot 0) of vehicle j into column j of ob; a vehicle past its last
    step (active False) adds no load factor (g_N of Eq. 22, of the tilted trim where `tilted`)."""
    p = work[_ix(o, P, j)]
    lam, mu = p * work[_ix(o, TERMS + PER_PCR, j)], work[_ix(o, TERMS + MU, j)]
    gn = lateral_load_factor(work[_ix(o, TERMS + ALPHA0, j)], work[_ix(o, TERMS + BETA0, j)], lam, mu,
                             work[_ix(o, TERMS + LOAD, j)], 1.0, 1.0, 1.0)  # fmt: skip
    if tilted:  # an untilted vehicle of the block keeps Eq. 22's rounding
        beta_t, alpha_t = _tilted_trim(work, o, j, TERMS, lam)
        tilted_gn = work[_ix(o, TERMS + LOAD, j)] * np.sqrt(alpha_t * alpha_t + beta_t * beta_t)
        gn = tilted_gn if work[_ix(o, TILTED, j)] > 0.0 else gn
    observe_step(ob, j, k, max_q_step, p, work[_ix(o, P0, j)], work[_ix(o, TERMS + PCR, j)], gn if active else 0.0, lock_floor)


@inlined
def _step(work, o, j, dt, tilted):
    """p after one RK4 step from slot 0 through slots 1 (middle) and 2 (end)."""
    x = work[_ix(o, P, j)]
    k1 = _rate(work, o, j, 0, x, tilted)
    k2 = _rate(work, o, j, 1, x + 0.5 * dt * k1, tilted)
    k3 = _rate(work, o, j, 1, x + 0.5 * dt * k2, tilted)
    k4 = _rate(work, o, j, 2, x + dt * k3, tilted)
    return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@inlined
def _observe_and_step(work, o, m, k, max_q_step, ob, lock_floor, dt, stored, tilted):
    """Step k of the block's first m vehicles: observed, then p stepped where the run goes on
    (stored: k before the vehicle's last step; fused: its samples reach 2k + 2). `stored` and
    `tilted` constants where called: the block's loops compiled for them."""
    for j in range(m):
        active = k <= work[_ix(o, LAST_STEP, j)] if stored else work[_ix(o, LAST, j)] >= 2 * k
        _observe(work, o, j, k, max_q_step, active, ob, lock_floor, tilted)
    for j in range(m):
        stepped = _step(work, o, j, dt, tilted)
        if (k < work[_ix(o, LAST_STEP, j)]) if stored else (work[_ix(o, LAST, j)] >= 2 * k + 2):
            work[_ix(o, P, j)] = stepped


@inlined
def _tilted(work, o, m):
    """Whether any of the block's first m vehicles has a tilt or unequal inertias (row TILTED)."""
    tilted = False
    for j in range(m):
        tilted |= work[_ix(o, TILTED, j)] > 0.0
    return tilted


@inlined
def _start(work, o, ob, m, members, per_vehicle, fresh):
    """Copy vehicles members[:m] into the block's work rows (p = p_i, the vehicle factors)
    and fresh observations (observe.new_observations) into ob."""
    for r in range(N_VEHICLE):
        for j in range(m):
            work[_ix(o, r, j)] = per_vehicle[r, members[j]]
    for j in range(m):
        factors = _vehicle_factors(work[_ix(o, MASS, j)], work[_ix(o, AREA, j)], work[_ix(o, LENGTH, j)],
                                   work[_ix(o, INERTIA, j)], work[_ix(o, ROLL_INERTIA, j)], work[_ix(o, WEIGHT, j)])  # fmt: skip
        for r in range(len(factors)):  # rows K_PCR .. K_TORQUE
            work[_ix(o, K_PCR + r, j)] = factors[r]
        work[_ix(o, OFFSET_D, j)], work[_ix(o, P, j)] = work[_ix(o, OFFSET, j)] / work[_ix(o, LENGTH, j)], work[_ix(o, P0, j)]
    for r in range(N_OBS):
        for j in range(m):
            ob[r, j] = fresh[r]


@inlined
def _next_slot(work, o, m):
    """The step's end becomes the next step's start."""
    for t in range(N_TERMS):
        for j in range(m):
            work[_ix(o, TERMS + t, j)] = work[_ix(o, TERMS + 2 * N_TERMS + t, j)]


@inlined
def _stored_sample(work, o, m, i, s, same, g, q, rho, v, ca, cna, cma, cmq, clp, cl0):
    """The roll equation's terms of a block's vehicles at stored sample i into slot s; `same`:
    they share trajectory g and their mass properties, so its terms are computed once."""
    if same:
        terms = _flight_terms_of(work, o, 0, q[g, i], rho[g, i], v[g, i], cna[g, i], cma[g, i], cmq[g, i], clp[g, i], cl0[g, i])
        for j in range(m):
            _set_terms(work, o, j, s, terms, q[g, i], ca[g, i])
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
    at or before its last step. work : (n_blocks * N_STORED * BLOCK,) the blocks' rows."""
    keep = history.shape[0] == obs.shape[1]
    for b in range(first, stop):
        o = b * N_STORED * BLOCK
        ob, members = np.empty((N_OBS, BLOCK)), np.empty(BLOCK, dtype=np.int64)
        m = block_hi[b] - block_lo[b]
        n_steps = 0
        for j in range(m):
            members[j] = order[block_lo[b] + j]
            n_steps = max(n_steps, last_step[traj[members[j]]])
        _start(work, o, ob, m, members, per_vehicle, fresh)
        for j in range(m):
            work[_ix(o, TRAJ, j)], work[_ix(o, LAST_STEP, j)] = traj[members[j]], last_step[traj[members[j]]]
        g, mq, tilted = traj[members[0]], max_q_step[traj[members[0]]], _tilted(work, o, m)
        for k in range(n_steps + 1):
            for s in range(0 if k == 0 else 1, 3 if k < n_steps else 1):
                flight = (q, rho, v, ca, cna, cma, cmq, clp, cl0)
                if s == 0:  # a slot number the compiler sees as a constant (see _sample)
                    _stored_sample(work, o, m, 2 * k, 0, block_same[b] > 0, g, *flight)
                elif s == 1:
                    _stored_sample(work, o, m, 2 * k + 1, 1, block_same[b] > 0, g, *flight)
                else:
                    _stored_sample(work, o, m, 2 * k + 2, 2, block_same[b] > 0, g, *flight)
            if keep:
                for j in range(m):
                    history[members[j], k] = work[_ix(o, P, j)]
            if tilted:
                _observe_and_step(work, o, m, k, mq, ob, lock_floor, dt, True, True)
            else:
                _observe_and_step(work, o, m, k, mq, ob, lock_floor, dt, True, False)
            _next_slot(work, o, m)
        for r in range(N_OBS):
            for j in range(m):
                obs[r, members[j]] = ob[r, j]


@inlined
def _take(work, o, m, k, s, at):
    """The fused kernel's sample 2k + s of its block (its trajectories' rows `at`, MID or END):
    the roll equation's terms into slot s, the highest q and the last valid sample. Called with
    literal s and `at`, so that every row is a constant: the compiler then knows that the rows
    do not overlap, without tests that would be too many to vectorise the loops."""
    for j in range(m):
        q, rho, v = work[_ix(o, PM + at + S_Q, j)], work[_ix(o, PM + at + S_RHO, j)], work[_ix(o, PM + at + S_V, j)]
        c = PM + at + S_COEFFICIENTS
        terms = _flight_terms_of(work, o, j, q, rho, v, work[_ix(o, c + 1, j)], work[_ix(o, c + 2, j)], work[_ix(o, c + 3, j)],
                                 work[_ix(o, c + 4, j)], work[_ix(o, c + 5, j)])  # fmt: skip
        _set_terms(work, o, j, s, terms, q, work[_ix(o, c, j)])
    for j in range(m):  # apart: loops of fewer rows vectorise
        qbar, alive = work[_ix(o, TERMS + s * N_TERMS + QBAR, j)], work[_ix(o, PM + point_mass.ALIVE, j)]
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
    blocks [first, stop), into obs[:, i] and max_q_step[i]; work : (n_blocks * N_FUSED * BLOCK,)
    the blocks' rows.

    Max q is the first highest q of the valid samples, its step (i + 1) // 2 for sample i
    (at most the last step), as FlightConditions.max_q_index and integrate_roll have it: the
    observations are made as if every step were through max q, and copied aside after the
    step each new highest q belongs to; the load factor's maximum is the whole run's."""
    dt = 2.0 * constants[C_SAMPLE_STEP]
    arrays = (drag, density, tables, nodes, cells, air, constants)
    for b in range(first, stop):
        o, lo = b * N_FUSED * BLOCK, b * BLOCK
        ob, aside = np.empty((N_OBS, BLOCK)), np.empty((N_OBS, BLOCK))
        members, again = np.empty(BLOCK, dtype=np.int64), np.empty(BLOCK, dtype=np.int64)
        m = min(BLOCK, h0.size - lo)
        for j in range(m):
            members[j] = lo + j
        _start(work, o, ob, m, members, per_vehicle, fresh)
        pm = o + PM * BLOCK  # the block's trajectories
        point_mass.start(work, pm, lo, m, BLOCK, h0, v0, gamma0)
        for j in range(m):
            work[_ix(o, LAST, j)], work[_ix(o, K_TOP, j)], work[_ix(o, K_MAX, j)] = 0.0, 0.0, 0.0
        tilted = _tilted(work, o, m)
        for k in range((n_samples - 1) // 2 + 1):
            for s in range(0 if k == 0 else 1, min(3, n_samples - 2 * k)):  # samples 2k + s
                # a slot number the compiler sees as a constant: constant rows (see _take)
                if s == 0:
                    point_mass.sample(work, pm, lo, m, BLOCK, END, True, again, *arrays)
                    _take(work, o, m, k, 0, END)
                elif s == 1:  # the step makes samples 2k + 1 and 2k + 2
                    point_mass.step(work, pm, lo, m, BLOCK, again, *arrays)
                    _take(work, o, m, k, 1, MID)
                else:
                    _take(work, o, m, k, 2, END)
            for j in range(m):
                last, top = work[_ix(o, LAST, j)], work[_ix(o, K_TOP, j)]
                # step k is the max-q step so far: a new highest q at samples 2k - 1 or 2k, or at
                # 2k + 1 where that is the last valid sample
                work[_ix(o, ASIDE, j)] = (last >= 2 * k) & ((top == k) | ((top == k + 1) & (last < 2 * k + 2)))
                if work[_ix(o, ASIDE, j)] > 0.0:
                    work[_ix(o, K_MAX, j)] = k
            if tilted:
                _observe_and_step(work, o, m, k, k, ob, lock_floor, dt, False, True)
            else:
                _observe_and_step(work, o, m, k, k, ob, lock_floor, dt, False, False)
            for r in range(N_OBS):
                for j in range(m):
                    if work[_ix(o, ASIDE, j)] > 0.0:
                        aside[r, j] = ob[r, j]
            running = 0
            for j in range(m):  # apart: a count in a loop above keeps it from vectorising
                running += work[_ix(o, LAST, j)] >= 2 * k + 2
            if running == 0:
                break
            _next_slot(work, o, m)
        for j in range(m):
            for r in range(N_OBS):
                obs[r, lo + j] = ob[r, j] if r == observe.MAX_GN else aside[r, j]
            max_q_step[lo + j] = work[_ix(o, K_MAX, j)]


def _blocks(traj: np.ndarray, max_q_step: np.ndarray, per_vehicle: np.ndarray):
    """Vehicles ordered by their trajectory's max-q step, the trajectory and the mass
    properties (rows MASS .. WEIGHT), cut into blocks of at most BLOCK that share one max-q
    step; `same` marks blocks whose vehicles also share one trajectory and mass properties."""
    order = np.lexsort((*per_vehicle[WEIGHT::-1], traj, max_q_step[traj]))
    key = max_q_step[traj[order]]
    starts = np.concatenate([[0], np.flatnonzero(np.diff(key)) + 1])
    stops = np.append(starts[1:], traj.size)
    lo = np.concatenate([np.arange(a, b, BLOCK) for a, b in zip(starts, stops)])
    hi = np.minimum(lo + BLOCK, np.repeat(stops, [len(range(a, b, BLOCK)) for a, b in zip(starts, stops)]))
    props = np.vstack([traj[order], per_vehicle[: WEIGHT + 1, order]])
    # a flag per block, as an int
    same = np.array([np.all(props[:, a:b] == props[:, a : a + 1]) for a, b in zip(lo, hi)], dtype=np.int64)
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
        new_observations(1)[:, 0], np.empty(lo.size * N_STORED * BLOCK), obs, history,
    )  # fmt: skip
    return RollResult.from_observations(obs, dt, max_q_step[traj], history if keep_history else None)


def integrate_roll_fused(entries: PointMasses, vehicles: RollVehicles, lock_floor: float) -> RollResult:
    """integrate_roll for vehicles that each fly their own point-mass trajectory, entry i
    for vehicle i (vehicles.traj unused), integrated alongside p without being stored."""
    obs, max_q_step = np.empty((N_OBS, entries.n)), np.zeros(entries.n, dtype=np.int64)
    n_blocks = -(-entries.n // BLOCK)
    run_blocks(_fused_kernel, n_blocks, *entries.arguments, entries.n_samples, vehicles.per_vehicle(), lock_floor,
               new_observations(1)[:, 0], np.empty(n_blocks * N_FUSED * BLOCK), obs, max_q_step)  # fmt: skip
    return RollResult.from_observations(obs, 2.0 * entries.step_s, max_q_step)
