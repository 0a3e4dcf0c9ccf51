"""The linear-dynamic model's equations of motion (tolerance.physics.linear): the rates of the
angular state and the roll rate, the paper's Eq. 1 in body axes with Eq. 21, and the terms of a
tilted principal axis and unequal transverse inertias (Eqs. L9-L11) and of the total incidence's
kinematics (Eq. L12), as docs/linear-model.md derives them.
"""

from __future__ import annotations

from numba import njit

from tolerance.physics.incidence import tangential_turn

# The kernels' helpers: compiled into them (no wrapper for Python), with contraction of a * b + c.
inlined = njit(forceinline=True, no_cpython_wrapper=True, error_model="numpy", fastmath={"contract"})


@inlined
def rates(dr, di, wr, wi, p, coefficients, spin, inertia, tilted):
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
