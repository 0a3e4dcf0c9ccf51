"""The 6-DOF's equations of motion: d(state)/dt of a block of rigid vehicles, as
tolerance.physics.sixdof integrates them (layout in tolerance.physics.sixdof_state).

Aerodynamics as in docs/physics.md ("The 6-DOF check"), at the reference point, moved to the
c.g.; the incidences are the axisymmetric body's (total angle of attack along the cross-flow).
A block's quantities are rows of fixed-length arrays (tolerance.physics.sixdof.BLOCK) so that the loops over
the vehicles vectorise: each stage of a derivative is a loop of its own, the table gathers
(which AVX2 code does not vectorise) in the shortest loop that can hold them, the arithmetic
around them in loops that do; atan2 and exp as straight-line code from
tolerance.physics.elementary. Density and speed of sound come from tables on a uniform
altitude grid (log-density interpolated linearly: exact for the exponential atmosphere).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from tolerance.physics.aero import TABLES, on_interval, row_interval
from tolerance.physics.atmosphere import grid_position, lerp
from tolerance.physics.block_kernels import ir_inlined
from tolerance.physics.elementary import EXP_SMALL_MAX, atan2_upper, exp_small
from tolerance.physics.sixdof_state import (
    A_CMA, A_GN, A_H, A_MACH, A_Q, A_U, A_V, A_VB, A_W, AREA, CM0, CN0, DY, DZ, INV_MASS, INV_WEIGHT, J0, JINV0, LENGTH,
    S_E0, S_E1, S_E2, S_E3, S_P, S_Q, S_R, S_VX, S_VY, S_VZ, S_X, S_Y, S_Z,
)  # fmt: skip

COEFFICIENTS = TABLES
# Scratch rows of one derivative evaluation: the body-to-inertial rotation matrix; the
# incidences; the density as rho_cell exp(arg) with its log; the altitude cell (its index as
# a float, the fraction of it), the cell's log-densities and speeds of sound (two rows each:
# its ends); then the coefficients.
W_R11, W_R12, W_R13, W_R21, W_R22, W_R23, W_R31, W_R32, W_R33, W_ALPHA, W_BETA = range(11)
W_RHO, W_ARG, W_LOG_RHO, W_SOUND, W_CELL, W_FRAC = 11, 12, 13, 15, 17, 18
W_COEF = 19
N_WORK = W_COEF + len(COEFFICIENTS)


@njit(cache=True, error_model="numpy")
def altitude(x, y, z, radius):
    """Altitude ft of the c.g. at (x, y, z) over a flat earth (radius 0) or a sphere of that radius."""
    if radius == 0.0:
        return -z
    return np.sqrt(x * x + y * y + (z - radius) ** 2) - radius


# The block's helpers are compiled into the kernel by numba (ir_inlined), so that the fixed row
# length of the block arrays is known there (the loops over the vehicles j then vectorise).
@ir_inlined
def _body_velocity(s, m, par, aux, work):
    """The rotation matrix of each quaternion and the velocity of the reference point in body axes."""
    for j in range(m):
        vx, vy, vz = s[S_VX, j], s[S_VY, j], s[S_VZ, j]
        p, q, r = s[S_P, j], s[S_Q, j], s[S_R, j]
        # Body-to-inertial rotation matrix of the quaternion, normalised: the RK4 stages leave it
        # off unit length by O(dt^2), and only the normalised form turns exactly with the body axes.
        inv_norm = 1.0 / np.sqrt(s[S_E0, j] * s[S_E0, j] + s[S_E1, j] * s[S_E1, j] + s[S_E2, j] * s[S_E2, j] + s[S_E3, j] * s[S_E3, j])
        e0, e1, e2, e3 = s[S_E0, j] * inv_norm, s[S_E1, j] * inv_norm, s[S_E2, j] * inv_norm, s[S_E3, j] * inv_norm
        r11, r12, r13 = 1.0 - 2.0 * (e2 * e2 + e3 * e3), 2.0 * (e1 * e2 - e0 * e3), 2.0 * (e1 * e3 + e0 * e2)
        r21, r22, r23 = 2.0 * (e1 * e2 + e0 * e3), 1.0 - 2.0 * (e1 * e1 + e3 * e3), 2.0 * (e2 * e3 - e0 * e1)
        r31, r32, r33 = 2.0 * (e1 * e3 - e0 * e2), 2.0 * (e2 * e3 + e0 * e1), 1.0 - 2.0 * (e1 * e1 + e2 * e2)
        dy, dz = par[DY, j], par[DZ, j]
        # Velocity at the reference point: v_cg + omega x (r_ref - r_cg), r_ref - r_cg = (0, -dY, -dZ).
        u = r11 * vx + r21 * vy + r31 * vz + r * dy - q * dz
        v = r12 * vx + r22 * vy + r32 * vz + p * dz
        w = r13 * vx + r23 * vy + r33 * vz - p * dy
        aux[A_V, j], aux[A_U, j], aux[A_VB, j], aux[A_W, j] = np.sqrt(u * u + v * v + w * w), u, v, w
        work[W_R11, j], work[W_R12, j], work[W_R13, j] = r11, r12, r13
        work[W_R21, j], work[W_R22, j], work[W_R23, j] = r21, r22, r23
        work[W_R31, j], work[W_R32, j], work[W_R33, j] = r31, r32, r33


@ir_inlined
def _incidences(m, aux, work):
    """Incidences of an axisymmetric body: the total angle of attack along the cross-flow (v, w).
    Equal to atan(w/u) when v = 0 and to asin(v/V) when w = 0; unlike that pair at combined
    incidence (a third-order difference), they turn exactly with the body axes."""
    for j in range(m):
        u, v, w = aux[A_U, j], aux[A_VB, j], aux[A_W, j]
        cross = np.sqrt(v * v + w * w)
        scale = atan2_upper(cross, u) / cross if cross > 0.0 else 0.0
        work[W_ALPHA, j], work[W_BETA, j] = scale * w, scale * v


@ir_inlined
def _air(s, m, atm, log_rho, rho, sound, width, h0, dh, radius, aux, work):
    """Altitude, density and Mach number from the atmosphere tables (flattened, `width` points a
    row). The density exp(L), L the log-density interpolated in its cell i, is taken as
    rho_i exp(L - L_i) (exp of a small argument: a series, in the vectorised force loop); the
    rare argument too large for the series takes exp(L) in a loop of its own."""
    for j in range(m):
        aux[A_H, j] = altitude(s[S_X, j], s[S_Y, j], s[S_Z, j], radius)
        work[W_CELL, j], work[W_FRAC, j] = grid_position(width, h0, dh, aux[A_H, j])
    for j in range(m):  # the gathers alone
        # unsigned indices: numba then leaves out the wraparound of negative ones
        i = np.uint64(atm[j] * width + int(work[W_CELL, j]))
        up = np.uint64(atm[j] * width + int(work[W_CELL, j]) + 1)
        work[W_RHO, j] = rho[i]
        work[W_LOG_RHO, j], work[W_LOG_RHO + 1, j] = log_rho[i], log_rho[up]
        work[W_SOUND, j], work[W_SOUND + 1, j] = sound[i], sound[up]
    large = False
    for j in range(m):
        f = work[W_FRAC, j]
        log_density = lerp(work[W_LOG_RHO, j], work[W_LOG_RHO + 1, j], f)
        arg = log_density - work[W_LOG_RHO, j]
        large |= abs(arg) > EXP_SMALL_MAX
        work[W_ARG, j], work[W_LOG_RHO, j] = arg, log_density
        aux[A_MACH, j] = aux[A_V, j] / lerp(work[W_SOUND, j], work[W_SOUND + 1, j], f)
    if large:
        for j in range(m):
            if abs(work[W_ARG, j]) > EXP_SMALL_MAX:
                work[W_RHO, j], work[W_ARG, j] = np.exp(work[W_LOG_RHO, j]), 0.0


@ir_inlined
def _coefficients(m, coef, nodes, aux, work):
    """The coefficients at each vehicle's Mach number: one interval search for all of its tables
    (the rows kept from the block's set-up when the table has one node)."""
    if nodes.size > 1:
        for j in range(m):
            i, w = row_interval(nodes, aux[A_MACH, j])
            for c in range(len(COEFFICIENTS)):
                work[W_COEF + c, j] = on_interval(coef[c, j], i, w)


@ir_inlined
def _motion(s, m, par, aux, work, ds, loads):
    """Forces and moments, and from them the rates of the state (gravity apart); with `loads`
    the lateral load factor too (the observed stage's: the others' is never read)."""
    for j in range(m):
        vx, vy, vz = s[S_VX, j], s[S_VY, j], s[S_VZ, j]
        p, q, r = s[S_P, j], s[S_Q, j], s[S_R, j]
        speed = aux[A_V, j]
        qbar = 0.5 * (work[W_RHO, j] * exp_small(work[W_ARG, j])) * speed * speed
        ca, cna, cma = work[W_COEF, j], work[W_COEF + 1, j], work[W_COEF + 2, j]
        cmq, clp, cl0 = work[W_COEF + 3, j], work[W_COEF + 4, j], work[W_COEF + 5, j]
        dy, dz, d = par[DY, j], par[DZ, j], par[LENGTH, j]
        alpha, beta = work[W_ALPHA, j], work[W_BETA, j]
        qs = qbar * par[AREA, j]
        # Forces and moments at the reference point (physics.md, 6-DOF check).
        fx, fy, fz = -ca * qs, -cna * beta * qs, -cna * alpha * qs
        rate = d / (2.0 * speed)
        ml = qs * d * clp * p * rate + qs * d * cl0  # roll damping, roll torque
        mm = qs * d * (par[CM0, j] + cma * alpha + cmq * q * rate)
        mn = qs * d * (par[CN0, j] - cma * beta + cmq * r * rate)
        # Moved to the c.g.: L - dY Z + dZ Y (Eq. 21's roll torque), M - dZ X, N + dY X (Eq. 12's -C_A dY).
        ml += -dy * fz + dz * fy
        mm -= dz * fx
        mn += dy * fx
        # Translation: m a = R F + m g (gravity below).
        inv_m = par[INV_MASS, j]
        ds[S_X, j], ds[S_Y, j], ds[S_Z, j] = vx, vy, vz
        ds[S_VX, j] = (work[W_R11, j] * fx + work[W_R12, j] * fy + work[W_R13, j] * fz) * inv_m
        ds[S_VY, j] = (work[W_R21, j] * fx + work[W_R22, j] * fy + work[W_R23, j] * fz) * inv_m
        ds[S_VZ, j] = (work[W_R31, j] * fx + work[W_R32, j] * fy + work[W_R33, j] * fz) * inv_m
        # Quaternion kinematics: e_dot = e (x) (0, omega) / 2.
        e0, e1, e2, e3 = s[S_E0, j], s[S_E1, j], s[S_E2, j], s[S_E3, j]
        ds[S_E0, j] = -0.5 * (e1 * p + e2 * q + e3 * r)
        ds[S_E1, j] = 0.5 * (e0 * p + e2 * r - e3 * q)
        ds[S_E2, j] = 0.5 * (e0 * q + e3 * p - e1 * r)
        ds[S_E3, j] = 0.5 * (e0 * r + e1 * q - e2 * p)
        # Euler's equations with the full inertia tensor: J omega_dot = M - omega x (J omega).
        hx = par[J0, j] * p + par[J0 + 1, j] * q + par[J0 + 2, j] * r
        hy = par[J0 + 3, j] * p + par[J0 + 4, j] * q + par[J0 + 5, j] * r
        hz = par[J0 + 6, j] * p + par[J0 + 7, j] * q + par[J0 + 8, j] * r
        tx, ty, tz = ml - (q * hz - r * hy), mm - (r * hx - p * hz), mn - (p * hy - q * hx)
        ds[S_P, j] = par[JINV0, j] * tx + par[JINV0 + 1, j] * ty + par[JINV0 + 2, j] * tz
        ds[S_Q, j] = par[JINV0 + 3, j] * tx + par[JINV0 + 4, j] * ty + par[JINV0 + 5, j] * tz
        ds[S_R, j] = par[JINV0 + 6, j] * tx + par[JINV0 + 7, j] * ty + par[JINV0 + 8, j] * tz
        aux[A_Q, j], aux[A_CMA, j] = qbar, cma
        if loads:
            aux[A_GN, j] = np.sqrt(fy * fy + fz * fz) * par[INV_WEIGHT, j]  # lateral load factor, g


@ir_inlined
def _gravity(s, m, radius, g0, frozen, ds):
    """Gravity, or the frozen conditions: loops of their own, so that none computes both."""
    if frozen:
        for j in range(m):
            vx, vy, vz, ax, ay, az = s[S_VX, j], s[S_VY, j], s[S_VZ, j], ds[S_VX, j], ds[S_VY, j], ds[S_VZ, j]
            along = (ax * vx + ay * vy + az * vz) / (vx * vx + vy * vy + vz * vz)
            ds[S_X, j], ds[S_Y, j], ds[S_Z, j] = 0.0, 0.0, 0.0
            ds[S_VX, j], ds[S_VY, j], ds[S_VZ, j] = ax - along * vx, ay - along * vy, az - along * vz
    elif radius == 0.0:
        for j in range(m):
            ds[S_VZ, j] += g0
    else:
        for j in range(m):
            cx, cy, cz = s[S_X, j], s[S_Y, j], s[S_Z, j] - radius
            dist = np.sqrt(cx * cx + cy * cy + cz * cz)
            k = -g0 * radius * radius / (dist * dist * dist)  # inverse-square gravity
            ds[S_VX, j], ds[S_VY, j], ds[S_VZ, j] = ds[S_VX, j] + k * cx, ds[S_VY, j] + k * cy, ds[S_VZ, j] + k * cz


@ir_inlined
def block_derivative(s, m, par, coef, nodes, atm, log_rho, rho, sound, width, h0, dh, radius, g0, frozen, ds, aux, work, loads):
    """ds = d(state)/dt of the first m states s (N_STATE, block) of a block; aux (N_AUX, block)
    the flight conditions there; work (N_WORK, block) scratch, whose coefficient rows are
    kept when the Mach table has one node. frozen: hold speed and altitude (no gravity, no
    position change, aerodynamic force normal to the velocity only). loads: aux's load factor
    too (else that row is left as it was)."""
    _body_velocity(s, m, par, aux, work)
    _incidences(m, aux, work)
    _air(s, m, atm, log_rho, rho, sound, width, h0, dh, radius, aux, work)
    _coefficients(m, coef, nodes, aux, work)
    _motion(s, m, par, aux, work, ds, loads)
    _gravity(s, m, radius, g0, frozen, ds)


def kernel_inputs(state, vehicles, aero, atmosphere, earth) -> tuple:
    """The kernels' arrays: states (N_STATE, n), parameters (N_PAR, n), Mach tables
    (len(COEFFICIENTS), n, n_nodes) and nodes, atmosphere rows (n,), the tables flattened (log
    density, density, speed of sound) and their points a row, earth."""
    n = state.shape[0]
    coef = np.stack([np.broadcast_to(getattr(aero, c), (n, aero.mach.size)) for c in COEFFICIENTS])
    log_rho = np.ascontiguousarray(atmosphere.log_density, dtype=float)
    return (np.ascontiguousarray(np.asarray(state, dtype=float).T), vehicles.packed(), np.ascontiguousarray(coef, dtype=float),
            np.asarray(aero.mach, dtype=float), np.ascontiguousarray(vehicles.atmosphere, dtype=np.int64), log_rho.ravel(),
            np.exp(log_rho).ravel(), np.ascontiguousarray(atmosphere.sound_speed, dtype=float).ravel(), log_rho.shape[1],
            atmosphere.h0_ft, atmosphere.step_ft, earth.radius_ft or 0.0, earth.gravity_ft_s2)  # fmt: skip
