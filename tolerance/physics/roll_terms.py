"""The rows of the analytical program's blocks (tolerance.physics.roll, .roll_fused) and what
goes into them: each vehicle's constants and the factors of Eqs. 11-22 that depend on it
alone, and at each sample the roll equation's terms, those its asymmetry makes its own apart
from those a block of one trajectory and one set of mass properties shares (read once for the
block's loops: roll._observe_and_step).
"""

from __future__ import annotations

import numpy as np

from tolerance.physics import point_mass
from tolerance.physics.block_kernels import inlined
from tolerance.physics.observe import N_OBS
from tolerance.physics.offset_frame import (  # fmt: skip
    AREA, CM0, CN0, INERTIA, LENGTH, MASS, N_VEHICLE, OFFSET, P0, ROLL_INERTIA, WEIGHT,
)
from tolerance.physics.point_mass import indexer
from tolerance.physics.trim import (  # fmt: skip
    critical_roll_rate, damping_ratio, lateral_load_factor, nonrolling_trim_alpha, nonrolling_trim_beta,
    roll_acceleration, roll_damping_rate, roll_torque_acceleration,
)

BLOCK = 256
# The distance between two rows of a block's work array, in doubles: a little more than BLOCK, so
# that a member's rows fall in different sets of the L1 cache (at 256 doubles, 2 KB, they fell
# in two of its 64 sets, and a loop touching thirty rows missed it on every vehicle).
ROW = BLOCK + 8
# Rows of a block's work array (n_rows, ROW apart, BLOCK of each used). Per-vehicle constants first (the rows of
# RollVehicles.per_vehicle, offset_frame.MASS .. TILTED, then the factors of Eqs. 11-22 that depend on the vehicle alone),
# then p, then the roll equation's terms at three samples (a step's start, middle and end);
# the fused kernel (roll_fused) adds its trajectories' state.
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
# row TERMS + s * N_TERMS + term: sample slot s = 0, 1, 2. A step's middle is slot 1, its start
# and end slots 0 and 2 on even steps, 2 and 0 on odd ones (so that its end is the next step's
# start without a copy: `start_slot`)
TERMS = LAST_STEP + 1
# The observations (observe's rows, N_OBS of them from OBSERVED): in the work array, at constant
# distances from its other rows, so that the observing loop vectorises (observe.observe_step).
OBSERVED = TERMS + 3 * N_TERMS
STEPPED = OBSERVED + N_OBS  # p after the step, kept where the run goes on
N_STORED = STEPPED + 1
# Fused: its trajectories' rows (point_mass, from row PM); the last valid sample, highest q so
# far and the step it belongs to, the step whose figures are kept aside (the max-q step), whether
# to keep them; the observations kept aside (N_OBS rows from KEPT).
PM = N_STORED
LAST, Q_TOP, K_TOP, K_MAX, ASIDE, KEPT = range(PM + point_mass.N_ROWS, PM + point_mass.N_ROWS + 6)
N_FUSED = KEPT + N_OBS


_ix = indexer(ROW)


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
    """Store the terms of vehicle j at sample slot s, from its `_flight_terms`."""
    _set_shared_terms(work, o, j, s, flight_terms, q)
    _set_own_terms(work, o, j, s, flight_terms, ca)


@inlined
def _set_shared_terms(work, o, j, s, flight_terms, q):
    """The terms of vehicle j at slot s that the vehicles of a block with one trajectory and one
    set of mass properties share (p_cr, 1 / p_cr, mu, the damping, g_N's factor, q, the torque)."""
    row = TERMS + s * N_TERMS
    pcr, per_pcr, mu, damp, _, load, _, torque = flight_terms
    work[_ix(o, row + PCR, j)], work[_ix(o, row + PER_PCR, j)], work[_ix(o, row + MU, j)] = pcr, per_pcr, mu
    work[_ix(o, row + DAMP, j)], work[_ix(o, row + LOAD, j)] = damp, load
    work[_ix(o, row + QBAR, j)], work[_ix(o, row + TORQUE, j)] = q, torque


@inlined
def _shared_terms(work, o, j, s):
    """(1 / p_cr, mu, the damping, the torque, g_N's factor, p_cr) of member j at slot s, as
    _set_shared_terms stores them."""
    row = TERMS + s * N_TERMS
    return (work[_ix(o, row + PER_PCR, j)], work[_ix(o, row + MU, j)], work[_ix(o, row + DAMP, j)],
            work[_ix(o, row + TORQUE, j)], work[_ix(o, row + LOAD, j)], work[_ix(o, row + PCR, j)])  # fmt: skip


@inlined
def _terms_of(work, o, j, s, shared):
    """_shared_terms of member j at slot s: `shared` where the block shares them (read before
    its loops: a value in a register), None to read the member's own."""
    if shared is None:
        return _shared_terms(work, o, j, s)
    return shared


@inlined
def _set_own_terms(work, o, j, s, flight_terms, ca):
    """The terms of vehicle j at slot s that its asymmetry makes its own: alpha_0 and beta_0
    (Eqs. 11-12, each C_m_alpha times a sum) and the roll acceleration (times dY)."""
    row = TERMS + s * N_TERMS
    _, _, _, _, accel, _, per_cma, _ = flight_terms
    work[_ix(o, row + ACCEL, j)] = accel * work[_ix(o, OFFSET, j)]
    work[_ix(o, row + ALPHA0, j)] = nonrolling_trim_alpha(work[_ix(o, CM0, j)], 1.0) * per_cma
    work[_ix(o, row + BETA0, j)] = nonrolling_trim_beta(work[_ix(o, CN0, j)], ca, work[_ix(o, OFFSET_D, j)], 1.0, 1.0) * per_cma


@inlined
def _start(work, o, m, members, per_vehicle, fresh):
    """Copy vehicles members[:m] into the block's work rows (p = p_i, the vehicle factors)
    and fresh observations (observe.new_observations) into its rows OBSERVED."""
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
            work[_ix(o, OBSERVED + r, j)] = fresh[r]
