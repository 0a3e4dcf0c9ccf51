"""Closed-form criteria (Eqs. 23-37) against the trim equations they come from."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from tolerance.critical import criterion_at_max_q
from tolerance.physics import criteria, trim

REF = dict(cna=0.67, cma=-0.0208, cmq=-0.95, ca=0.12, mass=2.704929, d=4.751365, inertia=2.705263, ix=0.3163414)


@given(st.floats(0.02, 0.45))
def test_out_of_plane_peak_torque_eq34(mu):
    """With beta_0 = 0 the largest torque over lambda is alpha_0 / [4 mu (1 - mu)] at
    lambda^2 = 1 - 2 mu (the branch below resonance), per unit C_N_alpha q S dY."""
    best = minimize_scalar(lambda lam: -trim.rolling_trim_alpha(1.0, 0.0, lam, mu), bounds=(0.0, 1.0), method="bounded",
                           options={"xatol": 1e-12})  # fmt: skip
    assert np.isclose(-best.fun, criteria.out_of_plane_peak_torque(1.0, 1.0, mu, 1.0, 1.0, 1.0), rtol=1e-8)
    assert np.isclose(best.x**2, 1 - 2 * mu, rtol=1e-5)


def test_in_plane_peak_is_at_resonance_eq26():
    """beta_0 < 0: the torque is largest at lambda = 1 and equals Eq. 26."""
    mu = 0.19
    lam = np.linspace(0.5, 1.5, 200001)
    torque = trim.roll_acceleration(trim.rolling_trim_alpha(0.0, -0.01, lam, mu), 0.67, 0.0025, 4e4, 0.92, 1.0)
    assert abs(lam[np.argmax(torque)] - 1.0) < 0.02  # the maximum is slightly off 1 by the mu^2 terms
    eq26 = criteria.resonant_roll_torque(-0.01, 0.0025, mu, 0.67, 4e4, 0.92)
    at_one = trim.roll_acceleration(trim.rolling_trim_alpha(0.0, -0.01, 1.0, mu), 0.67, 0.0025, 4e4, 0.92, 1.0)
    assert np.isclose(at_one, eq26, rtol=1e-12)


def test_eq37_joins_eq31_and_eq36():
    xi = criteria.lag_coefficient(REF["cna"], REF["cmq"], REF["mass"], REF["d"], REF["inertia"], REF["ix"])
    gamma, eta, dy = np.radians(-32.0), 1 / 23500.0, 0.0025
    beta0 = criteria.in_plane_critical_product(xi, eta, gamma, REF["cna"]) / dy
    alpha0 = criteria.out_of_plane_critical_product(xi, eta, gamma, REF["cna"]) / dy
    cn0 = criteria.cn0_from_beta0(beta0, REF["ca"], dy, REF["cma"], REF["d"])
    cm0 = criteria.cm0_from_alpha0(alpha0, REF["cma"])
    assert beta0 < 0 and alpha0 < 0 and cm0 < 0 < cn0
    assert np.isclose(cn0, criteria.in_plane_from_out_of_plane(cm0, REF["ca"], dy, REF["d"]), rtol=1e-12)


def test_eq31_balances_eq28_against_eq30():
    """At the critical product the resonant roll acceleration (Eq. 28) equals the growth of p_cr (Eq. 30)."""
    xi = criteria.lag_coefficient(REF["cna"], REF["cmq"], REF["mass"], REF["d"], REF["inertia"], REF["ix"])
    gamma, eta, v, p = np.radians(-32.0), 1 / 23500.0, 19500.0, 20.0
    product = criteria.in_plane_critical_product(xi, eta, gamma, REF["cna"])
    p_dot = criteria.resonant_roll_acceleration(product, 1.0, REF["cna"], v, p, xi)
    assert np.isclose(p_dot, criteria.critical_rate_growth(p, eta, v, gamma), rtol=1e-12)


@given(st.floats(0.3, 3.0), st.floats(0.005, 0.2))
def test_minimum_in_plane_cn0_eq32_33(scale_xi, margin_fraction):
    """Eq. 31 with Eq. 12 gives C_n0(dY) = (beta_0 dY)_cr C_m_alpha / dY + C_A dY / d; its
    minimum over dY is Eq. 32, reached at Eq. 33."""
    xi = scale_xi * criteria.lag_coefficient(REF["cna"], REF["cmq"], REF["mass"], REF["d"], REF["inertia"], REF["ix"])
    gamma, eta, d, ca = np.radians(-32.0), 1 / 23500.0, REF["d"], REF["ca"]
    cma = -margin_fraction * REF["cna"]  # static margin dX = margin_fraction * d
    product = criteria.in_plane_critical_product(xi, eta, gamma, REF["cna"])

    def cn0(dy):
        return criteria.cn0_from_beta0(product / dy, ca, dy, cma, d)

    dx = criteria.static_margin_ft(REF["cna"], cma, d)
    cn0_min = criteria.minimum_in_plane_cn0(xi, eta, ca, dx, gamma, d)
    dy_min = criteria.offset_at_minimum(cn0_min, ca, d)
    best = minimize_scalar(cn0, bounds=(1e-6, 1.0), method="bounded", options={"xatol": 1e-12})
    assert np.isclose(best.fun, cn0_min, rtol=1e-6)
    assert np.isclose(best.x, dy_min, rtol=1e-3)


def test_modified_trim_angle_eq23():
    assert np.isclose(np.degrees(criteria.modified_trim_angle(0.0, 0.000260, -0.0208)), 0.716, atol=1e-3)


def test_criterion_of_the_reference(reference):
    crit = criterion_at_max_q(reference)
    assert abs(crit["t_max_q_s"] - 35.0) < 0.5
    assert np.isclose(crit["eta_per_ft"], 1 / 23500.0)
    assert crit["cn0"] > 0 > crit["cm0"]
