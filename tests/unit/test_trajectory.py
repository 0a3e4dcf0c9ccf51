"""Point-mass trajectory: ballistic limits, Allen-Eggers, energy and angular momentum, steps."""

import numpy as np
import pytest

from tolerance.physics.aero import AeroTables
from tolerance.physics.atmosphere import ExponentialAtmosphere, StandardAtmosphere, tabulate_atmosphere
from tolerance.physics.trajectory import COEFFICIENTS, TABLE_MARGIN_FT, Earth, point_mass_trajectory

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


# --- the batched kernel against the scheme as it was written before it (plain numpy) ---------


def numpy_rk4(h0, v0, gamma0, mass, area, aero, atmosphere, earth, step, n_samples, end):
    """RK4 of each entry (arrays (n,)) with a step of two samples and the cubic Hermite sample
    between, in plain numpy: ln(rho) and the speed of sound linear between the 10-ft points of
    the atmosphere's table from -20,000 ft, C_A by table_lookup, numpy's exp, sin and cos, each
    trajectory frozen once a step would end below `end`. Returns (h, V, gamma, rho, q, Mach, coefficients dict) (n, n_samples) and last (n,)."""
    table = tabulate_atmosphere(atmosphere, 1, -TABLE_MARGIN_FT, float(h0.max()) + TABLE_MARGIN_FT)
    grid = table.h0_ft + table.step_ft * np.arange(table.sound_speed.shape[1])

    def air(h):
        return np.exp(np.interp(h, grid, table.log_density[0])), np.interp(h, grid, table.sound_speed[0])

    def rates(h, v, g):
        rho, a = air(h)
        ca = aero.at("ca", (v / a)[:, None])[:, 0]
        radius = earth.radius_ft or 0.0
        gravity = earth.gravity_ft_s2 * (radius / (radius + h)) ** 2 if radius else earth.gravity_ft_s2
        curvature = 1.0 / (radius + h) if radius else 0.0
        return v * np.sin(g), -0.5 * rho * v * v * area * ca / mass - gravity * np.sin(g), (v * curvature - gravity / v) * np.cos(g)

    state = [np.array(h0, dtype=float), np.array(v0, dtype=float), np.array(gamma0, dtype=float)]
    out, last, alive = np.empty((3, h0.size, n_samples)), np.zeros(h0.size, dtype=int), np.ones(h0.size, dtype=bool)
    out[:, :, 0] = state
    dt = 2.0 * step  # a step of two samples, the one between from the cubic Hermite interpolant
    for k in range(1, n_samples, 2):
        k1 = rates(*state)
        k2 = rates(*(x + 0.5 * dt * d for x, d in zip(state, k1)))
        k3 = rates(*(x + 0.5 * dt * d for x, d in zip(state, k2)))
        k4 = rates(*(x + dt * d for x, d in zip(state, k3)))
        new = [x + dt / 6.0 * (a + 2 * b + 2 * c + d) for x, a, b, c, d in zip(state, k1, k2, k3, k4)]
        alive &= new[0] > end
        new = [np.where(alive, n, x) for n, x in zip(new, state)]
        middle = [0.5 * (x + y) + 0.125 * dt * (a - b) for x, y, a, b in zip(state, new, k1, rates(*new))]
        out[:, :, k] = np.where(alive, middle, state)
        if k + 1 < n_samples:
            out[:, :, k + 1] = new
        state, last = new, np.where(alive, min(k + 1, n_samples - 1), last)
    h, v, g = out
    rho, a = air(h)
    return h, v, g, rho, 0.5 * rho * v * v, v / a, {c: aero.at(c, v / a) for c in COEFFICIENTS}, last


MACH_TABLE = AeroTables(np.array([2.0, 5.0, 12.0, 20.0]), *(np.array([row]) for row in (
    [0.150, 0.132, 0.120, 0.114], [0.62, 0.65, 0.67, 0.68], [-0.026, -0.0232, -0.0208, -0.0196], [-0.80, -0.88, -0.95, -1.0],
    [-0.01, -0.012, -0.015, -0.02])))  # fmt: skip


@pytest.mark.parametrize("atmosphere", [ATM, StandardAtmosphere()], ids=["exponential", "us1976"])
@pytest.mark.parametrize("earth", [Earth(32.174), Earth(32.174, R_EARTH)], ids=["flat", "spherical"])
@pytest.mark.parametrize("aero", [tables(0.12), MACH_TABLE], ids=["one-row", "mach-table"])
def test_batched_trajectories_equal_the_one_at_a_time_scheme(atmosphere, earth, aero):
    """Every field of every sample to 1e-12 relative (altitude: 1e-12 of the entry's, near the
    ground), the same last samples: the same scheme, only vectorised."""
    rng = np.random.default_rng(4)
    n = 6
    entries = (rng.normal(400000, 5000, n), rng.normal(19500, 500, n), np.radians(rng.uniform(-40, -20, n)),
               rng.normal(2.7, 0.1, n), np.full(n, 0.9185228))  # fmt: skip
    many = AeroTables(aero.mach, *(np.repeat(getattr(aero, c), n, axis=0) for c in COEFFICIENTS))
    got = point_mass_trajectory(*entries, many, atmosphere, earth, 0.1, 120.0, 0.0)
    h, v, g, rho, q, mach, coefficients, last = numpy_rk4(*entries, aero, atmosphere, earth, 0.1, got.h_ft.shape[1] + 3, 0.0)
    assert np.array_equal(got.last, last) and got.h_ft.shape[1] == last.max() + 1
    s = np.s_[:, : got.h_ft.shape[1]]
    assert np.allclose(got.h_ft, h[s], rtol=0, atol=1e-12 * entries[0].max())
    for name, want in [("v_ft_s", v), ("gamma_rad", g), ("rho_slug_ft3", rho), ("q_psf", q), ("mach", mach), *coefficients.items()]:
        assert np.allclose(getattr(got, name), want[s], rtol=1e-12, atol=0), name


def test_entries_with_their_own_exponential_atmospheres_equal_their_tables():
    """Exponential atmospheres that differ per entry take the formula; each equals its own
    tabulated run to 1e-12 (the table of ln(rho) is exact to rounding)."""
    heights = np.array([21000.0, 23500.0, 26000.0])
    n = heights.size
    many = AeroTables(MACH_TABLE.mach, *(np.repeat(getattr(MACH_TABLE, c), n, axis=0) for c in COEFFICIENTS))
    entry = (np.full(n, 400000.0), np.full(n, 19500.0), np.full(n, np.radians(-32.0)), np.full(n, 2.7), np.full(n, 0.92))
    together = point_mass_trajectory(*entry, many, ExponentialAtmosphere(0.0023769, heights), Earth(32.174), 0.1, 120.0, 0.0)
    for i, height in enumerate(heights):
        alone = point_mass_trajectory(*(x[i : i + 1] for x in entry), MACH_TABLE, ExponentialAtmosphere(0.0023769, height),
                                      Earth(32.174), 0.1, 120.0, 0.0)  # fmt: skip
        assert together.last[i] == alone.last[0]
        k = alone.last[0] + 1
        for name in ("v_ft_s", "rho_slug_ft3", "q_psf", "cma"):
            assert np.allclose(getattr(together, name)[i, :k], getattr(alone, name)[0, :k], rtol=1e-12, atol=0), name


def test_a_climbing_entry_stays_inside_the_tables():
    """Faster than circular speed on the spherical earth a shallow entry climbs: the tables
    reach as high as it can, so that its density still follows the atmosphere's formula."""
    f = point_mass_trajectory(np.array([400000.0]), np.array([30000.0]), np.array([np.radians(-1.0)]), np.array([2.7]),
                              np.array([0.92]), tables(0.12), ATM, Earth(32.174, R_EARTH), 0.5, 300.0, 0.0)  # fmt: skip
    assert f.h_ft.max() > 400000.0 + 100000.0
    assert np.allclose(f.rho_slug_ft3[0], ATM.density(f.h_ft[0]), rtol=1e-12, atol=0)
