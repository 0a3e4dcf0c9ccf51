"""The linear model's inputs (tolerance.physics.linear): the flight conditions of every
trajectory sample (rows F_*), the per-vehicle constants (rows K_*) that the kernel multiplies
them by, the tilt's and unequal inertias' (Eqs. L9-L11) among them, and the entry state in the
frame of the c.g. offset. docs/linear-model.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from tolerance.physics.block_kernels import block_kernel, run_blocks
from tolerance.physics.offset_frame import RollVehicles, turn_about_x
from tolerance.physics.trajectory import FlightConditions

# Flight conditions per trajectory sample, the last axis of the kernel's table: the products
# of q, q / V and the coefficients that the equations take, and (-C_m_alpha q)^(1/2) for p_cr.
F_LIFT, F_STIFF, F_DAMP, F_AXIAL, F_Q, F_NORMAL, F_ROLL_DAMP, F_PCR, F_ROLL_TORQUE = range(9)
N_FLIGHT = 9
# Per-vehicle constants, rows of the kernel's `const` array: the mass properties and trim
# moments the flight conditions are multiplied by, so that the time loop divides by nothing.
K_LIFT, K_MOMENT, K_DAMP, K_AXIAL, K_YAW, K_PITCH, K_ROLL, K_ROLL_DAMP, K_SPIN, K_PCR, K_LOAD, K_ROLL_TORQUE = range(12)
# Then those of a tilt and unequal transverse inertias (Eqs. L9-L11), all 0 for the paper's
# vehicle (K_TILTED 0 too: the block then leaves them out).
K_DJ, K_RHO, K_DET, K_TILT_Y, K_TILT_Z, K_ROLL_XY, K_ROLL_XZ, K_ROLL_DJ, K_ROLL_YZ, K_TILTED = range(12, 22)
N_CONST = 22


@dataclass(frozen=True)
class AngularState:
    """Entry attitude and transverse rates in the frame of the c.g. offset, each (n,):
    beta_rad, alpha_rad (delta = beta + i alpha), q_rad_s, r_rad_s (Omega = -r + i q)."""

    beta_rad: np.ndarray
    alpha_rad: np.ndarray
    q_rad_s: np.ndarray
    r_rad_s: np.ndarray


def entry_angular_state(alpha_rad, beta_rad, q_rad_s, r_rad_s, offset_angle_rad) -> AngularState:
    """The entry incidences alpha = atan(w/u), beta = asin(v/V) and body rates (q, r), given in
    body axes, in the frame turned by offset_angle = atan2(dZ, dY) about X, as the 6-DOF's
    initial_state takes them. The incidences are the total angle of attack split along the
    cross-flow, as the 6-DOF's aerodynamics measure them."""
    a, b, q, r, angle = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (alpha_rad, beta_rad, q_rad_s, r_rad_s, offset_angle_rad)))
    u, v, w = np.cos(a) * np.cos(b), np.sin(b), np.sin(a) * np.cos(b)  # velocity direction, body axes
    v_off, w_off = turn_about_x(v, w, angle)
    cross = np.hypot(v_off, w_off)
    scale = np.divide(np.arctan2(cross, u), cross, out=np.zeros_like(cross), where=cross > 0.0)
    q_off, r_off = turn_about_x(q, r, angle)
    return AngularState(scale * v_off, scale * w_off, q_off, r_off)


def vehicle_constants(vehicles: RollVehicles) -> np.ndarray:
    """The kernel's per-vehicle constants (N_CONST, n), each multiplying one flight condition
    (F_*) in a coefficient of the equations (the comments)."""
    m, s, d = vehicles.mass_slug, vehicles.area_ft2, vehicles.length_ft
    inertia, roll, dy = vehicles.inertia_slug_ft2, vehicles.roll_inertia_slug_ft2, vehicles.offset_ft
    moment = s * d / inertia  # 1 / I' = q S d / I, per q
    rows = {
        K_LIFT: s / m,  # a = (C_N_alpha - C_A) (q / V) S / m
        K_MOMENT: moment,  # C_m_alpha / I'
        K_DAMP: s * d * d / (2.0 * inertia),  # C_mq (d / 2V) / I' = C_mq (q / V) S d^2 / (2 I)
        K_AXIAL: dy / d * moment,  # -C_n0' / I' = (C_A dY / d - C_n0) / I' (Eq. 12's trim at the c.g.)
        K_YAW: -vehicles.cn0 * moment,
        K_PITCH: vehicles.cm0 * moment,  # C_m0 / I'
        K_ROLL: s * dy / roll,  # Eq. 21: l_x / I_x = C_N_alpha alpha dY q S / I_x
        K_ROLL_DAMP: s * d * d / (2.0 * roll),  # C_lp (p d / 2V) q S d / I_x
        K_SPIN: (inertia - roll) / inertia,  # k
        K_PCR: np.sqrt(s * d / (inertia - roll)),  # Eq. 18: p_cr = [-C_m_alpha q S d / (I - I_x)]^(1/2)
        K_LOAD: s / vehicles.weight_lb,  # Eq. 22 with the actual delta: g_N = C_N_alpha |delta| q S / W
        K_ROLL_TORQUE: s * d / roll,  # C_l0 q S d / I_x
        **_inertia_constants(vehicles),
    }
    n = vehicles.traj.size
    return np.ascontiguousarray(np.stack([np.broadcast_to(np.asarray(rows[k], dtype=float), (n,)) for k in range(N_CONST)]))


def _inertia_constants(vehicles: RollVehicles) -> dict[int, np.ndarray]:
    """The rows K_DJ .. K_TILTED: Q / I = rho + i dj, 1 / (1 - |Q / I|^2), P / I, and over I_x
    the products and 2 (I_y - I_z) / 2 of the roll equation (Eqs. L9-L11)."""
    inertia, roll = np.asarray(vehicles.inertia_slug_ft2, dtype=float), vehicles.roll_inertia_slug_ft2
    half, pyz = vehicles.half_difference_slug_ft2, vehicles.product_yz_slug_ft2
    pxy, pxz = vehicles.product_xy_slug_ft2, vehicles.product_xz_slug_ft2
    dj, rho = half / inertia, pyz / inertia
    tilted = (np.asarray(half) != 0.0) | (np.asarray(pyz) != 0.0) | (np.asarray(pxy) != 0.0) | (np.asarray(pxz) != 0.0)
    return {K_DJ: dj, K_RHO: rho, K_DET: 1.0 / (1.0 - dj * dj - rho * rho), K_TILT_Y: pxy / inertia, K_TILT_Z: pxz / inertia,
            K_ROLL_XY: pxy / roll, K_ROLL_XZ: pxz / roll, K_ROLL_DJ: 2.0 * half / roll, K_ROLL_YZ: pyz / roll,
            K_TILTED: tilted.astype(float)}  # fmt: skip


# Rows of the kernels' angular state (N_STATE, n): the incidence delta = beta + i alpha (offset
# frame), the transverse rate Omega = -r + i q, the roll rate p.
X_DELTA_RE, X_DELTA_IM, X_OMEGA_RE, X_OMEGA_IM, X_P = range(5)
N_STATE = 5


def entry_rows(start: AngularState, vehicles: RollVehicles) -> np.ndarray:
    """The kernels' state at entry (N_STATE, n), rows X_DELTA_RE .. X_P."""
    rows = (start.beta_rad, start.alpha_rad, -np.asarray(start.r_rad_s), start.q_rad_s, vehicles.p0_rad_s)
    return np.stack([np.broadcast_to(np.asarray(a, dtype=float), (vehicles.traj.size,)) for a in rows])


@njit(cache=True, error_model="numpy", forceinline=True, no_cpython_wrapper=True)
def flight_fields(q, v, ca, cna, cma, cmq, clp, cl0):
    """The flight conditions F_* of one sample (dynamic pressure q, speed v and the
    coefficients there), in F_* order. Compiled without contraction, so that every kernel that
    calls it has the same values to the bit."""
    qv = q / v
    return (cna - ca) * qv, cma * q, cmq * qv, ca * q, q, cna * q, clp * qv, np.sqrt(-cma * q), cl0 * q


@block_kernel
def _flight_table(first, stop, q, v, ca, cna, cma, cmq, clp, cl0, table):
    """table[g, i] = the F_* of trajectory g at sample i, for g in [first, stop)."""
    for g in range(first, stop):
        for i in range(q.shape[1]):
            f = flight_fields(q[g, i], v[g, i], ca[g, i], cna[g, i], cma[g, i], cmq[g, i], clp[g, i], cl0[g, i])
            for r in range(N_FLIGHT):
                table[g, i, r] = f[r]


def flight_table(flight: FlightConditions) -> np.ndarray:
    """(n_traj, n_samples, N_FLIGHT): the flight conditions F_* at every sample, the fields of
    one sample contiguous (a vehicle's row is read by a gathered load)."""
    table = np.empty(flight.q_psf.shape + (N_FLIGHT,))
    run_blocks(_flight_table, table.shape[0], flight.q_psf, flight.v_ft_s, flight.ca, flight.cna, flight.cma, flight.cmq,
               flight.clp, flight.cl0, table)  # fmt: skip
    return table
