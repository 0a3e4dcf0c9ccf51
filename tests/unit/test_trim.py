"""Trim and trim amplification (Eqs. 2-22): the compact forms against the paper's own
G1/G2/G3 algebra, limits, and signs."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tolerance.physics import trim

finite = dict(allow_nan=False, allow_infinity=False)
# Physically plausible ranges around the reference vehicle (ft, slug, s, rad).
vehicle = st.fixed_dictionaries(
    {
        "q": st.floats(1.0, 1e5, **finite),
        "v": st.floats(1e3, 3e4, **finite),
        "mass": st.floats(0.5, 20.0, **finite),
        "area": st.floats(0.1, 5.0, **finite),
        "d": st.floats(0.5, 10.0, **finite),
        "inertia": st.floats(0.5, 20.0, **finite),
        "ix_ratio": st.floats(0.01, 0.9, **finite),
        "cna": st.floats(0.1, 3.0, **finite),
        "cma": st.floats(-0.5, -1e-3, **finite),
        "cmq": st.floats(-5.0, 0.0, **finite),
        "ca": st.floats(0.0, 1.0, **finite),
        "cm0": st.floats(-1e-2, 1e-2, **finite),
        "cn0": st.floats(-1e-2, 1e-2, **finite),
        "dy": st.floats(-0.05, 0.05, **finite),
        "p": st.floats(-100.0, 100.0, **finite),
    }
)


def paper_trim(v):
    """alpha_T, beta_T from Eqs. 2-10 as printed (the G algebra), independent of the compact form."""
    rho = 2.0 * v["q"] / v["v"] ** 2
    ix = v["ix_ratio"] * v["inertia"]
    i_prime = v["inertia"] / (v["q"] * v["area"] * v["d"])  # I' = I / (q S d)
    m_prime = v["mass"] * v["v"] / (v["q"] * v["area"])  # m' = m V / (q S)
    p = v["p"]
    d_coef = v["cma"] / i_prime + p**2 * (1.0 - ix / v["inertia"])  # Eq. 5
    e_coef = p * (v["cna"] / m_prime * (1.0 - ix / v["inertia"]) - v["cmq"] * v["d"] / (2.0 * v["v"] * i_prime))  # Eq. 6
    h_coef = (v["cn0"] * v["d"] - v["ca"] * v["dy"]) / (i_prime * v["d"])  # Eq. 7
    g2 = d_coef - 1j * e_coef  # Eq. 3
    g3 = -h_coef + 1j * v["cm0"] / i_prime  # Eq. 4
    delta_t = -g3 / g2  # Eq. 8, delta = beta + i alpha
    return delta_t.imag, delta_t.real, rho, ix


def compact(v):
    alpha_t_paper, beta_t_paper, rho, ix = paper_trim(v)
    pcr = trim.critical_roll_rate(v["cma"], v["q"], v["area"], v["d"], v["inertia"], ix)
    mu = trim.damping_ratio(rho, v["cna"], v["cmq"], v["cma"], v["area"], v["d"], v["mass"], v["inertia"], ix)
    a0 = trim.nonrolling_trim_alpha(v["cm0"], v["cma"])
    b0 = trim.nonrolling_trim_beta(v["cn0"], v["ca"], v["dy"], v["cma"], v["d"])
    lam = v["p"] / pcr
    return (alpha_t_paper, beta_t_paper), (trim.rolling_trim_alpha(a0, b0, lam, mu), trim.rolling_trim_beta(a0, b0, lam, mu)), (a0, b0, lam, mu)


@settings(max_examples=300, deadline=None)
@given(vehicle)
def test_compact_trim_equals_paper_algebra(v):
    (alpha_p, beta_p), (alpha_c, beta_c), _ = compact(v)
    scale = max(abs(alpha_p), abs(beta_p), 1e-300)
    assert abs(alpha_c - alpha_p) <= 1e-9 * scale
    assert abs(beta_c - beta_p) <= 1e-9 * scale


@settings(max_examples=200, deadline=None)
@given(vehicle)
def test_compact_trim_equals_rotated_amplified_vector(v):
    """alpha_T = |R||delta_0| cos(phi_0 + dphi), beta_T = |R||delta_0| sin(...) (Eqs. 13-20)."""
    _, (alpha_c, beta_c), (a0, b0, lam, mu) = compact(v)
    r = np.sqrt(trim.amplification_squared(lam, mu))
    phi = np.arctan2(b0, a0) + trim.amplification_phase(lam, mu)
    mag = r * np.hypot(a0, b0)
    scale = max(mag, 1e-300)
    assert abs(mag * np.cos(phi) - alpha_c) <= 1e-9 * scale
    assert abs(mag * np.sin(phi) - beta_c) <= 1e-9 * scale


def test_amplification_at_resonance():
    mu = np.array([0.01, 0.19, 0.5])
    assert np.allclose(np.sqrt(trim.amplification_squared(1.0, mu)), 1.0 / (2.0 * mu), rtol=1e-14)
    assert np.allclose(trim.amplification_phase(1.0, mu), np.pi / 2, rtol=1e-14)


def test_amplification_limits():
    mu = 0.19
    # Not rolling: the rolling trim is the non-rolling trim.
    assert trim.rolling_trim_alpha(0.01, -0.02, 0.0, mu) == 0.01
    assert trim.rolling_trim_beta(0.01, -0.02, 0.0, mu) == -0.02
    # Far above resonance |R| -> lambda^-2 (the paper: little roll change before first resonance).
    lam = np.array([30.0, 100.0, 1000.0])
    assert np.allclose(np.sqrt(trim.amplification_squared(lam, mu)) * lam**2, 1.0, rtol=2e-3)
    # Phase: in (0, 90 deg) below resonance, (90, 180 deg) above, for p > 0.
    below, above = trim.amplification_phase(np.array([0.5, 0.9]), mu), trim.amplification_phase(np.array([1.1, 3.0]), mu)
    assert np.all((below > 0) & (below < np.pi / 2)) and np.all((above > np.pi / 2) & (above < np.pi))


@given(st.floats(-0.01, 0.01), st.floats(-0.01, 0.01), st.floats(0.01, 10.0), st.floats(0.01, 0.9))
def test_mirror_symmetry(alpha0, beta0, lam, mu):
    """Spinning the other way with the out-of-plane trim reversed is the mirror image:
    alpha_T(-alpha_0, beta_0, -lambda) = -alpha_T(alpha_0, beta_0, lambda)."""
    assert trim.rolling_trim_alpha(-alpha0, beta0, -lam, mu) == -trim.rolling_trim_alpha(alpha0, beta0, lam, mu)


def test_in_plane_torque_sign_raises_abs_roll_rate():
    """Offset along +Y, beta_0 < 0 (C_n0 > C_A dY / d): the torque has the sign of p on
    both sides of resonance; out of plane (beta_0 = 0) it reverses where lambda crosses 1."""
    lam = np.array([-3.0, -1.0, -0.5, 0.5, 1.0, 3.0])
    torque = trim.roll_acceleration(trim.rolling_trim_alpha(0.0, -0.01, lam, 0.19), 0.67, 0.0025, 4e4, 0.92, 0.32)
    assert np.all(np.sign(torque) == np.sign(lam))
    out = trim.roll_acceleration(trim.rolling_trim_alpha(-0.01, 0.0, np.array([0.5, 2.0]), 0.19), 0.67, 0.0025, 4e4, 0.92, 0.32)
    assert out[0] < 0 < out[1]  # alpha_0 < 0 (C_m0 < 0): spins up above resonance, down below


def test_damping_ratio_matches_E_of_eq6():
    """E = -2 mu lambda C_m_alpha / I' ties Eq. 17 to Eq. 6 (an independent algebraic check)."""
    v = dict(q=4.4e4, v=12100.0, mass=2.705, area=0.9185, d=4.751, inertia=2.705, ix_ratio=0.1169,
             cna=0.67, cma=-0.0208, cmq=-0.95, ca=0.12, cm0=0.0, cn0=0.0, dy=0.0025, p=20.0)  # fmt: skip
    rho = 2 * v["q"] / v["v"] ** 2
    ix = v["ix_ratio"] * v["inertia"]
    i_prime = v["inertia"] / (v["q"] * v["area"] * v["d"])
    m_prime = v["mass"] * v["v"] / (v["q"] * v["area"])
    e_coef = v["p"] * (v["cna"] / m_prime * (1 - ix / v["inertia"]) - v["cmq"] * v["d"] / (2 * v["v"] * i_prime))
    pcr = trim.critical_roll_rate(v["cma"], v["q"], v["area"], v["d"], v["inertia"], ix)
    mu = trim.damping_ratio(rho, v["cna"], v["cmq"], v["cma"], v["area"], v["d"], v["mass"], v["inertia"], ix)
    assert np.isclose(e_coef, -2 * mu * (v["p"] / pcr) * v["cma"] / i_prime, rtol=1e-12)
    # and D of Eq. 5 is (C_m_alpha / I')(1 - lambda^2) with p_cr of Eq. 18
    d_coef = v["cma"] / i_prime + v["p"] ** 2 * (1 - ix / v["inertia"])
    assert np.isclose(d_coef, v["cma"] / i_prime * (1 - (v["p"] / pcr) ** 2), rtol=1e-12)


def test_load_factor_eq22():
    a0, b0, lam, mu = 0.003, -0.004, 1.0, 0.2
    gn = trim.lateral_load_factor(a0, b0, lam, mu, 0.67, 4e4, 0.92, 87.0)
    assert np.isclose(gn, 0.67 * (0.005 / (2 * mu)) * 4e4 * 0.92 / 87.0, rtol=1e-12)
