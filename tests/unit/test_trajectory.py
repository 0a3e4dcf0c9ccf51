"""Point-mass trajectory: ballistic limits, Allen-Eggers, energy and angular momentum, steps."""

import numpy as np
import pytest

from tolerance.physics.aero import AeroTables
from tolerance.physics.atmosphere import ExponentialAtmosphere
from tolerance.physics.trajectory import Earth, point_mass_trajectory

ATM = ExponentialAtmosphere(0.0023769, 23500.0)
R_EARTH = 20902231.0


def tables(ca):
    one = lambda x: np.array([[x]])  # noqa: E731
    return AeroTables(np.array([0.0]), one(ca), one(0.67), one(-0.0208), one(-0.95), one(0.0))


def fly(ca=0.12, earth=Earth(32.174), step=0.05, h0=400000.0, v0=19500.0, gamma=-32.0, end=0.0, t_max=120.0):
    return point_mass_trajectory(np.array([h0]), np.array([v0]), np.array([np.radians(gamma)]), np.array([2.704929]),
                                 np.array([0.9185228]), tables(ca), ATM, earth, step, t_max, end)  # fmt: skip


def test_no_drag_flat_earth_is_a_parabola():
    f = fly(ca=0.0, t_max=30.0)
    t = f.t_s[: f.last[0] + 1]
    v0z = 19500.0 * np.sin(np.radians(-32.0))
    assert np.allclose(f.h_ft[0, : t.size], 400000.0 + v0z * t - 0.5 * 32.174 * t**2, rtol=0, atol=1e-6)
    # horizontal velocity is constant
    vx = f.v_ft_s[0] * np.cos(f.gamma_rad[0])
    assert np.allclose(vx[: t.size], 19500.0 * np.cos(np.radians(-32.0)), rtol=1e-12)


def test_no_drag_spherical_earth_is_a_conic():
    """Energy V^2/2 - mu/r and angular momentum r V cos(gamma) are constant on a Kepler orbit."""
    earth = Earth(32.174, R_EARTH)
    f = fly(ca=0.0, earth=earth, t_max=200.0, step=0.1)
    n = f.last[0] + 1
    r = R_EARTH + f.h_ft[0, :n]
    v, g = f.v_ft_s[0, :n], f.gamma_rad[0, :n]
    mu = 32.174 * R_EARTH**2
    energy = 0.5 * v**2 - mu / r
    momentum = r * v * np.cos(g)
    assert np.ptp(energy) / abs(energy[0]) < 1e-10
    assert np.ptp(momentum) / momentum[0] < 1e-10


def test_straight_line_entry_follows_allen_eggers():
    """Without gravity, V = V_i exp[(rho - rho_i) / (2 beta eta sin(gamma))], beta = m / (C_A S)."""
    f = fly(earth=Earth(1e-12), end=20000.0)
    n = f.last[0] + 1
    beta = 2.704929 / (0.12 * 0.9185228)
    rho, rho_i = f.rho_slug_ft3[0, :n], ATM.density(400000.0)
    expected = 19500.0 * np.exp((rho - rho_i) * 23500.0 / (2 * beta * np.sin(np.radians(-32.0))))
    assert np.allclose(f.v_ft_s[0, :n], expected, rtol=1e-7)
    # max q = beta eta |sin(gamma)| V_i^2 / (2 e), at rho = beta eta |sin(gamma)| (Allen-Eggers);
    # q is flat at its maximum, so the sampled maximum is close to the true one
    q_max = beta / 23500.0 * np.sin(np.radians(32.0)) * 19500.0**2 / (2 * np.e)
    assert f.q_psf[0].max() == pytest.approx(q_max, rel=1e-5)


def test_max_q_converged_in_step():
    coarse, fine = fly(step=0.1), fly(step=0.05)
    assert coarse.q_psf.max() == pytest.approx(fine.q_psf.max(), rel=1e-6)
    assert coarse.t_s[coarse.max_q_index()[0]] == pytest.approx(fine.t_s[fine.max_q_index()[0]], abs=0.1)


def test_stops_at_end_altitude_and_freezes():
    f = fly(end=10000.0)
    last = f.last[0]
    assert f.h_ft[0, last] > 10000.0
    assert np.all(f.h_ft[0, last:] == f.h_ft[0, last])
    # one more step would have gone below the end altitude
    assert f.h_ft[0, last] + f.v_ft_s[0, last] * np.sin(f.gamma_rad[0, last]) * f.step_s < 10000.0 + 1000.0


def test_batch_of_trajectories_equals_single_runs():
    h0 = np.array([400000.0, 380000.0])
    many = point_mass_trajectory(h0, np.array([19500.0, 21000.0]), np.radians([-32.0, -25.0]), np.array([2.7, 3.1]),
                                 np.array([0.92, 0.95]), AeroTables(np.array([0.0]), np.array([[0.12], [0.1]]),
                                 np.ones((2, 1)), -np.ones((2, 1)), -np.ones((2, 1)), np.zeros((2, 1))),
                                 ATM, Earth(32.174), 0.05, 120.0, 0.0)  # fmt: skip
    one = point_mass_trajectory(h0[1:], np.array([21000.0]), np.radians([-25.0]), np.array([3.1]), np.array([0.95]),
                                AeroTables(np.array([0.0]), np.array([[0.1]]), np.ones((1, 1)), -np.ones((1, 1)),
                                -np.ones((1, 1)), np.zeros((1, 1))), ATM, Earth(32.174), 0.05, 120.0, 0.0)  # fmt: skip
    n = one.last[0] + 1
    assert many.last[1] == one.last[0]
    assert np.array_equal(many.q_psf[1, :n], one.q_psf[0, :n])
