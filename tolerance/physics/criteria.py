"""Closed-form persistent roll-resonance criteria (Eqs. 23-37 of the 1969 paper).

Vectorised over numpy arrays; ft, slug, s, rad. The criteria assume a constant-velocity,
constant-flight-path entry into an exponential atmosphere with constant coefficients; for
Mach-dependent coefficients the paper evaluates them at maximum dynamic pressure.
"""

from __future__ import annotations

import numpy as np


def modified_trim_angle(cm0, cn0, cma):
    """delta'_0 = [(-C_m0/C_m_alpha)^2 + (C_n0/C_m_alpha)^2]^(1/2)  (Eq. 23), rad."""
    return np.hypot(cm0 / cma, cn0 / cma)


def modified_trim_orientation(cm0, cn0):
    """phi'_0 = atan(-C_n0 / C_m0), measured from the i alpha axis  (Eq. 24), rad."""
    return np.arctan2(-cn0, cm0)


def resonant_lateral_force(beta0, mu, cna, q, area):
    """F_z,res = C_N_alpha (beta_0 / 2 mu) q S  (Eq. 25), lb."""
    return cna * beta0 / (2.0 * mu) * q * area


def resonant_roll_torque(beta0, dy, mu, cna, q, area):
    """l_x,res = -C_N_alpha (beta_0 dY / 2 mu) q S  (Eq. 26), ft lb."""
    return -cna * beta0 * dy / (2.0 * mu) * q * area


def lag_coefficient(cna, cmq, mass, d, inertia, roll_inertia):
    """xi = [C_N_alpha / m - C_mq d^2 / (2 (I - I_x))] I_x  (Eq. 29; the text's C_m0 is C_mq)."""
    return (cna / mass - cmq * d * d / (2.0 * (inertia - roll_inertia))) * roll_inertia


def resonant_roll_acceleration(beta0, dy, cna, velocity, p, xi):
    """p_dot,res = -C_N_alpha V p (beta_0 dY) / xi  (Eq. 28), rad/s^2."""
    return -cna * velocity * p * beta0 * dy / xi


def critical_rate_growth(p, eta, velocity, gamma):
    """(p_dot_cr)_res = -p eta V sin(gamma) / 2  (Eq. 30), rad/s^2."""
    return -p * eta * velocity * np.sin(gamma) / 2.0


def in_plane_critical_product(xi, eta, gamma, cna):
    """(beta_0 dY)_cr = xi eta sin(gamma_i) / (2 C_N_alpha)  (Eq. 31), rad ft (< 0)."""
    return xi * eta * np.sin(gamma) / (2.0 * cna)


def out_of_plane_critical_product(xi, eta, gamma, cna):
    """(alpha_0 dY)_cr = xi eta sin(gamma_i) / C_N_alpha  (Eq. 36), rad ft (< 0)."""
    return xi * eta * np.sin(gamma) / cna


def cn0_from_beta0(beta0, ca, dy, cma, d):
    """C_n0 = beta_0 C_m_alpha + C_A dY / d  (Eq. 12 solved for C_n0)."""
    return beta0 * cma + ca * dy / d


def cm0_from_alpha0(alpha0, cma):
    """C_m0 = -alpha_0 C_m_alpha  (Eq. 11 solved for C_m0)."""
    return -alpha0 * cma


def in_plane_from_out_of_plane(cm0_cr, ca, dy, d):
    """(C_n0)_cr = -(C_m0)_cr / 2 + C_A dY / d  (Eq. 37)."""
    return -cm0_cr / 2.0 + ca * dy / d


def minimum_in_plane_cn0(xi, eta, ca, static_margin_ft, gamma, d):
    """(C_n0)_min = (-2 xi eta C_A dX sin(gamma_i) / d^2)^(1/2)  (Eq. 32)."""
    return np.sqrt(-2.0 * xi * eta * ca * static_margin_ft * np.sin(gamma) / (d * d))


def offset_at_minimum(cn0_min, ca, d):
    """(dY)_min = (C_n0)_min d / (2 C_A)  (Eq. 33), ft."""
    return cn0_min * d / (2.0 * ca)


def static_margin_ft(cna, cma, d):
    """dX = -C_m_alpha d / C_N_alpha, the static margin as a length, ft."""
    return -cma * d / cna


def out_of_plane_peak_torque(alpha0, dy, mu, cna, q, area):
    """Largest roll torque for beta_0 = 0, l_x = C_N_alpha q S dY alpha_0 / [4 mu (1 - mu)],
    reached at lambda^2 = 1 - 2 mu  (Eq. 34 with the dY the print lost), ft lb."""
    return cna * q * area * dy * alpha0 / (4.0 * mu * (1.0 - mu))
