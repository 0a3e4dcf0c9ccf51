"""The 6-DOF: invariants with the aerodynamics off, linear theory at frozen flight conditions,
step convergence, the frame rotation, and agreement with the analytical roll program."""

import dataclasses

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tolerance.models import analytical, sixdof
from tolerance.models.batch import earth_of, flight_conditions, make_batch
from tolerance.physics import sixdof as six
from tolerance.physics import trim
from tolerance.physics.aero import AeroTables, lookup_row, table_lookup
from tolerance.physics.inertia import inertia_tensor
from tolerance.physics.atmosphere import (
    ExponentialAtmosphere,
    StandardAtmosphere,
    on_grid,
    tabulate_atmosphere,
)
from tolerance.physics.trajectory import Earth, point_mass_trajectory
from tolerance.specs import VehicleConfig, load
from tolerance.units import RAD_PER_DEG

from ..conftest import CONFIGS, numba_threads

G0 = 32.174
R_EARTH = 6371000.0 / 0.3048


def batch_of(config, **columns):
    """A batch from dotted paths given with '__' for '.' (one value or a list per path)."""
    return make_batch(config, {k.replace("__", "."): np.atleast_1d(v) for k, v in columns.items()})


def with_step(config, step_s):
    return config.model_copy(update={"numerics": config.numerics.model_copy(update={"sixdof_step_s": step_s})})


def rotation(e):
    """Body-to-inertial matrices (n, 3, 3) of quaternions (n, 4), scalar first."""
    w, x, y, z = e.T
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)  # fmt: skip


def quiet(batch):
    """Physics inputs of a batch with every aerodynamic force and moment off."""
    state0, veh, aero, table = sixdof.inputs(batch)
    zeros = np.zeros(batch.n)
    veh = dataclasses.replace(veh, cm0=zeros, cn0=zeros)
    return state0, veh, AeroTables(aero.mach, *(np.zeros_like(aero.ca) for _ in range(5))), table


def fly(state0, veh, aero, table, earth, step_s, time_s, stride=1, frozen=False):
    run = six.integrate_sixdof(state0, veh, aero, table, earth, step_s, time_s, 0.0,
                               np.zeros(state0.shape[0], dtype=np.int64), 0.9, stride, frozen)  # fmt: skip
    return run.history


# --- tables --------------------------------------------------------------------------------


@pytest.mark.parametrize("atmosphere", [StandardAtmosphere(), ExponentialAtmosphere(np.array([0.0023769]), np.array([23500.0]))])
def test_atmosphere_tables_match_the_atmosphere_objects(atmosphere):
    """Log-density and sound speed interpolated on the 10-ft grid: within 1e-5 of the functions
    everywhere (the 1976 layer kinks are the worst; 1e-5 in rho moves p_cr by 5e-6), and the
    exponential density exact to rounding."""
    table = tabulate_atmosphere(atmosphere, 1, -5000.0, 450000.0)
    h = np.random.default_rng(0).uniform(-1000.0, 440000.0, 20000)
    rho = np.array([np.exp(on_grid(table.log_density[0], table.h0_ft, table.step_ft, x)) for x in h])
    sound = np.array([on_grid(table.sound_speed[0], table.h0_ft, table.step_ft, x) for x in h])
    exact = np.asarray(atmosphere.density(h[:, None])).reshape(-1)
    assert np.max(np.abs(rho / exact - 1.0)) < (1e-12 if isinstance(atmosphere, ExponentialAtmosphere) else 1e-5)
    assert np.max(np.abs(sound / atmosphere.speed_of_sound(h) - 1.0)) < 1e-5


@settings(max_examples=50, deadline=None)
@given(st.floats(-2.0, 40.0))
def test_compiled_mach_lookup_is_the_aero_table_rule(mach):
    nodes = np.array([2.0, 5.0, 20.0])
    values = np.array([[0.3, -0.1, 0.7]])
    assert lookup_row(nodes, values[0], mach) == pytest.approx(table_lookup(nodes, values, np.array([mach]))[0], abs=1e-15)


@settings(max_examples=50, deadline=None)
@given(st.floats(-30, 30), st.floats(-30, 30), st.floats(-89, -1), st.floats(-np.pi, np.pi))
def test_entry_state_has_the_given_incidences(alpha_deg, beta_deg, gamma_deg, offset_angle):
    a, b, g = alpha_deg * RAD_PER_DEG, beta_deg * RAD_PER_DEG, gamma_deg * RAD_PER_DEG
    s = six.initial_state(300000.0, 19500.0, g, a, b, 1.0, 2.0, 3.0, offset_angle)[0]
    assert np.linalg.norm(s[six.QUATERNION]) == pytest.approx(1.0, abs=1e-14)
    assert s[six.VELOCITY] == pytest.approx(19500.0 * np.array([np.cos(g), 0.0, -np.sin(g)]), abs=1e-9)
    u, v, w = rotation(s[None, six.QUATERNION])[0].T @ s[six.VELOCITY]
    assert (np.arctan2(w, u), np.arcsin(v / 19500.0)) == pytest.approx((a, b), abs=1e-12)
    assert (s[six.S_Z], *s[six.RATES]) == (-300000.0, 1.0, 2.0, 3.0)


# --- aerodynamics off ------------------------------------------------------------------------


def test_ballistic_parabola_on_the_flat_earth(reference):
    """RK4 integrates a quadratic exactly: the c.g. follows x0 + v0 t + g t^2/2 to rounding, and
    the run stops at the first step below the end altitude."""
    state0, veh, aero, table = quiet(make_batch(reference))
    h = fly(state0, veh, aero, table, Earth(G0), 0.01, 200.0)[0]
    t = h[:, six.H_T, None]
    expected = state0[0, six.POSITION] + state0[0, six.VELOCITY] * t + 0.5 * np.array([0.0, 0.0, G0]) * t**2
    assert np.max(np.abs(h[:, six.H_POSITION] - expected)) < 1e-6
    last = h[-1, six.H_STATE : six.H_VELOCITY.stop]
    assert -last[2] > 0.0 and -(last[2] + 0.01 * last[5] + 0.5 * G0 * 1e-4) <= 0.0


def test_kepler_conic_on_the_spherical_earth(reference):
    """Inverse-square gravity: energy and angular momentum about the centre conserved, and the
    altitude and speed those of the point-mass trajectory without drag on the same earth."""
    batch = batch_of(reference, entry__velocity_ft_s=24000.0, entry__flight_path_angle_deg=-3.0)
    state0, veh, aero, table = quiet(batch)
    earth = Earth(G0, R_EARTH)
    h = fly(state0, veh, aero, table, earth, 0.02, 120.0)[0]
    r = h[:, six.H_POSITION] - np.array([0.0, 0.0, R_EARTH])
    v = h[:, six.H_VELOCITY]
    energy = 0.5 * np.sum(v * v, 1) - G0 * R_EARTH**2 / np.linalg.norm(r, axis=1)
    momentum = np.cross(r, v)
    assert np.max(np.abs(energy / energy[0] - 1.0)) < 1e-12
    assert np.max(np.linalg.norm(momentum - momentum[0], axis=1)) < 1e-12 * np.linalg.norm(momentum[0])
    drag_free = point_mass_trajectory(np.array([400000.0]), np.array([24000.0]), np.array([-3.0 * RAD_PER_DEG]),
                                      np.array([1.0]), np.array([1.0]), aero.take(np.array([0])),
                                      ExponentialAtmosphere(0.0023769, 23500.0), earth, 0.1, 120.0, 0.0)  # fmt: skip
    assert h[::5, six.H_AUX + six.A_H] == pytest.approx(drag_free.h_ft[0], abs=1e-6)
    assert np.linalg.norm(v[::5], axis=1) == pytest.approx(drag_free.v_ft_s[0], abs=1e-8)
    assert abs(h[-1, six.H_AUX + six.A_H] - 400000.0) > 50000.0  # the arc is long enough to test


@settings(max_examples=25, deadline=None)
@given(st.floats(0.8, 1.2), st.floats(0.8, 1.2), st.floats(-0.1, 0.1), st.floats(-0.1, 0.1),
       st.floats(1.0, 40.0) | st.floats(-40.0, -1.0), st.floats(-2.0, 2.0), st.floats(-2.0, 2.0))  # fmt: skip
def test_torque_free_rotation_conserves_momentum_and_energy(reference, pitch, yaw, ixy, ixz, p, q, r):
    """Unequal pitch and yaw inertia and products of inertia: the angular momentum in the inertial
    frame and the rotational energy stay constant (RK4 error ~ (omega dt)^4, here < 1e-9)."""
    m = reference.mass
    inertia = inertia_tensor(m.roll_inertia_slug_ft2, pitch * m.pitch_inertia_slug_ft2,
                             yaw * m.pitch_inertia_slug_ft2, ixy, ixz)  # fmt: skip
    state0, veh, aero, table = quiet(make_batch(reference))
    state0[0, six.RATES] = p, q, r
    h = fly(state0, dataclasses.replace(veh, inertia=inertia), aero, table, Earth(G0), 0.0005, 2.0)[0]
    omega = h[:, six.H_RATES]
    body = omega @ inertia[0].T
    momentum = np.einsum("nij,nj->ni", rotation(h[:, six.H_QUATERNION]), body)
    energy = 0.5 * np.sum(omega * body, 1)
    assert np.max(np.linalg.norm(momentum - momentum[0], axis=1)) < 1e-8 * np.linalg.norm(momentum[0])
    assert np.max(np.abs(energy / energy[0] - 1.0)) < 1e-8


# --- frozen flight conditions: linear theory (Eqs. 1-10) -----------------------------------------


def frozen(reference, p, step_s, time_s, **columns):
    """Fly at the speed, density and Mach of 12,000 ft/s at 32,000 ft (about max q) held fixed,
    C_A = 0 (so that the lift slope is C_N_alpha, as in Eq. 1) and no c.g. offset (p stays p).
    Returns delta = beta + i alpha (n,) and the linear-theory constants of Eqs. 2-7."""
    columns = {"entry__altitude_ft": 32000.0, "entry__velocity_ft_s": 12000.0, "entry__roll_rate_rad_s": p,
               "aero__table__0__ca": 0.0, "asymmetry__cg_offset_y_ft": 0.0, **columns}  # fmt: skip
    batch = batch_of(reference, **columns)
    h = fly(*sixdof.inputs(batch), earth_of(batch), step_s, time_s, frozen=True)[0]
    u, v, w = (h[:, six.H_AUX + k] for k in (six.A_U, six.A_VB, six.A_W))
    speed, qbar = h[0, six.H_AUX + six.A_V], h[0, six.H_AUX + six.A_Q]
    c = {k.split(".")[-1]: batch[k][0] for k in batch.columns}
    m, s, d, inertia, ix = c["mass_slug"], c["reference_area_ft2"], c["reference_length_ft"], c["pitch_inertia_slug_ft2"], c["roll_inertia_slug_ft2"]
    i_prime, m_prime = inertia / (qbar * s * d), m * speed / (qbar * s)
    a, b = c["cna_per_rad"] / m_prime, c["cmq_per_rad"] * d / (2.0 * speed * i_prime)
    g1 = a - b + 1j * p * (2.0 - ix / inertia)  # Eq. 2
    dd = c["cma_per_rad"] / i_prime + p * p * (1.0 - ix / inertia)  # Eq. 5
    e = p * (a * (1.0 - ix / inertia) - b)  # Eq. 6
    g2 = dd - 1j * e + a * b  # Eq. 3, with the product of the damping terms that Eq. 1 drops
    g3 = -c["cn0"] / i_prime + 1j * c["cm0"] / i_prime  # Eq. 4 (dY = 0)
    conditions = {"q": qbar, "ab": a * b, "rho": 2.0 * qbar / speed**2, "g1": g1, "g2": g2, "g3": g3, "p_end": h[-1, six.H_ROLL_RATE], **c}
    return np.arcsin(v / np.sqrt(u * u + v * v + w * w)) + 1j * np.arctan2(w, u), conditions


def fitted_exponents(x, step_s):
    """Exponents s_j of x_k = sum_j K_j exp(s_j k step) (two modes): linear prediction."""
    lhs = np.stack([x[:-2], x[1:-1]], 1)
    c0, c1 = np.linalg.lstsq(lhs, x[2:], rcond=None)[0]
    return np.log(np.roots([1.0, -c1, -c0])) / step_s


@pytest.mark.parametrize("p", [0.0, 20.0, 41.0, 80.0])
def test_frozen_angular_motion_has_the_linear_theory_modes(reference, p):
    """The free motion about zero trim is two modes exp(s t), s the roots of s^2 + G1 s - G2 = 0
    (Eq. 1 in body axes): nutation and precession at Im(s) + p in the non-rolling frame,
    damping -Re(s). Fitted exponents agree to 3e-4; the product a b that Eq. 1 drops is 10x that."""
    delta, c = frozen(reference, p, 0.002, 1.0, asymmetry__cm0=0.0, asymmetry__cn0=0.0)
    fitted = np.sort_complex(fitted_exponents(delta, 0.002) * 1j) / 1j
    theory = np.sort_complex(np.roots([1.0, c["g1"], -c["g2"]]) * 1j) / 1j
    assert np.max(np.abs(fitted - theory) / np.abs(theory)) < 3e-4
    as_printed = np.sort_complex(np.roots([1.0, c["g1"], -(c["g2"] - c["ab"])]) * 1j) / 1j
    assert np.max(np.abs(as_printed - theory) / np.abs(theory)) > 3e-3


@pytest.mark.parametrize("lam", [0.5, 1.0, 2.0])
def test_frozen_motion_settles_on_the_rolling_trim(reference, lam):
    """Held p, C_mq = 0 (Eq. 1 then exact to first order) and C_N_alpha ten times larger so that
    the modes decay within seconds: delta settles on delta_T of trim.rolling_trim_alpha/beta."""
    m = reference.mass
    qbar = frozen(reference, 1.0, 0.001, 0.001)[1]["q"]
    p = lam * trim.critical_roll_rate(-0.0208, qbar, m.reference_area_ft2, m.reference_length_ft,
                                      m.pitch_inertia_slug_ft2, m.roll_inertia_slug_ft2)  # fmt: skip
    columns = {"asymmetry__cm0": 1e-5, "asymmetry__cn0": 1e-5, "aero__table__0__cmq_per_rad": 0.0,
               "aero__table__0__cna_per_rad": 6.7, "entry__alpha_deg": 0.0, "entry__yaw_rate_rad_s": 0.0}  # fmt: skip
    delta, c = frozen(reference, p, 0.001, 6.0, **columns)
    slowest = -np.max(np.roots([1.0, c["g1"], -c["g2"]]).real)
    assert slowest * 6.0 > 15.0  # the transient has decayed by e^-15
    mu = trim.damping_ratio(c["rho"], 6.7, 0.0, -0.0208, m.reference_area_ft2, m.reference_length_ft, m.mass_slug,
                            m.pitch_inertia_slug_ft2, m.roll_inertia_slug_ft2)  # fmt: skip
    alpha0, beta0 = trim.nonrolling_trim_alpha(1e-5, -0.0208), trim.nonrolling_trim_beta(1e-5, 0.0, 0.0, -0.0208, m.reference_length_ft)
    expected = trim.rolling_trim_beta(alpha0, beta0, lam, mu) + 1j * trim.rolling_trim_alpha(alpha0, beta0, lam, mu)
    assert abs(delta[-1] - expected) < 3e-4 * abs(expected)
    assert c["p_end"] == pytest.approx(p, rel=1e-12)


# --- full entries of the reference vehicle ---------------------------------------------------

CASES = {"asymmetry.cn0": [0.0001, 0.0006, 0.0], "asymmetry.cm0": [0.0, 0.0, -0.001]}  # subcritical, in, out


def p_every_roll_step(config, step_s):
    """p (n, n_samples) of the three CASES sampled every 0.1 s."""
    batch = make_batch(with_step(config, step_s), CASES)
    run = sixdof.integrate(batch, int(round(0.1 / step_s)))
    return run.history[:, : int(run.last_step.min() * step_s / 0.1) + 1, six.H_ROLL_RATE]


def test_roll_history_converges_at_fourth_order(reference):
    """Halving the step from 2 ms shrinks the change of p(t) 16-fold (RK4), and 2 ms is within
    1e-3 rad/s of 1 ms throughout the entry."""
    p = [p_every_roll_step(reference, dt) for dt in (0.002, 0.001, 0.0005)]
    n = min(x.shape[1] for x in p)
    coarse, fine = (np.max(np.abs(a[:, :n] - b[:, :n]), axis=1) for a, b in ((p[0], p[1]), (p[1], p[2])))
    assert np.all((12.0 < coarse / fine) & (coarse / fine < 20.0))
    assert np.all(coarse < 1e-3)


def test_the_default_step_holds_the_figures_of_a_half_millisecond(reference):
    """The default step (8 ms, docs/batched-kernels.md "The 6-DOF step") against 0.5 ms: the
    critical in-plane C_n0 within 0.001 %, p at max q and the peak load factor within 0.05 %
    (measured 0.0000 %, 0.0001 % and 0.011 %; the issue's bar is 0.1 %)."""
    from tolerance.critical import critical_asymmetry
    from tolerance.models import evaluator

    figures = []
    for config in (reference, with_step(reference, 0.0005)):
        critical = critical_asymmetry(config, "in", evaluator("sixdof", config), rel_tol=1e-6).simulated
        table = sixdof.outcomes(make_batch(config, CASES))
        figures.append((critical, table["p_max_q_rad_s"].to_numpy(), table["max_load_factor_g"].to_numpy()))
    (c8, p8, g8), (c05, p05, g05) = figures
    assert reference.numerics.sixdof_step_s == 0.008
    assert abs(c8 / c05 - 1.0) < 1e-5
    np.testing.assert_allclose(p8, p05, rtol=5e-4)
    np.testing.assert_allclose(g8, g05, rtol=5e-4)


def test_agrees_with_the_analytical_program_away_from_the_thresholds(reference):
    """Roll rate at max q within 5 % of the analytical program (the paper's comparison): below
    the in-plane threshold, well above it, and an out-of-plane roll-up ahead of p_cr."""
    batch = make_batch(reference, CASES)
    six_dof, linear = sixdof.outcomes(batch), analytical.outcomes(batch)
    assert list(six_dof.columns) == list(linear.columns)
    assert np.all(np.abs(six_dof["p_max_q_rad_s"] / linear["p_max_q_rad_s"] - 1.0) < 0.05)
    assert list(six_dof["roll_class"]) == list(linear["roll_class"])


@pytest.mark.parametrize("angle", [np.pi / 2, 2.0])
def test_offset_off_the_y_axis_flies_the_rotated_case(reference, angle):
    """The c.g. offset turned by `angle` about X, with the trim moments, entry incidences and
    rates turned alike (rotate_to_offset_frame undoes it), is the same vehicle: the same roll
    history, and the same alpha_T, beta_T in the offset frame."""
    c, s = np.cos(angle), np.sin(angle)
    a, b = 0.3 * RAD_PER_DEG, 0.1 * RAD_PER_DEG
    direction = np.array([np.cos(a) * np.cos(b), np.sin(b), np.sin(a) * np.cos(b)])
    turned = np.array([direction[0], c * direction[1] - s * direction[2], s * direction[1] + c * direction[2]])
    cm0, cn0, q, r, dy = 0.0002, 0.0004, 0.02, 0.07, 0.0025
    along_y = batch_of(reference, asymmetry__cm0=cm0, asymmetry__cn0=cn0, entry__alpha_deg=a / RAD_PER_DEG,
                       entry__beta_deg=b / RAD_PER_DEG, entry__pitch_rate_rad_s=q, entry__yaw_rate_rad_s=r)  # fmt: skip
    rotated = batch_of(
        reference, asymmetry__cg_offset_y_ft=c * dy, asymmetry__cg_offset_z_ft=s * dy,
        asymmetry__cm0=c * cm0 - s * cn0, asymmetry__cn0=s * cm0 + c * cn0,
        entry__alpha_deg=np.arctan2(turned[2], turned[0]) / RAD_PER_DEG, entry__beta_deg=np.arcsin(turned[1]) / RAD_PER_DEG,
        entry__pitch_rate_rad_s=c * q - s * r, entry__yaw_rate_rad_s=s * q + c * r,
    )  # fmt: skip
    (first, _), (second, _) = sixdof.simulate(along_y), sixdof.simulate(rotated)
    assert len(first) == len(second)
    for column in ("p_rad_s", "alpha_t_rad", "beta_t_rad", "g_n"):
        assert np.max(np.abs(first[column] - second[column])) < 1e-9


def test_own_max_q_is_the_point_mass_max_q(reference):
    """The classifier's max q (from the point-mass trajectory) is within 0.05 s of the 6-DOF's
    own peak of rho V^2 / 2 at the c.g., even with the induced drag of a large rolling trim."""
    batch = make_batch(reference, {"asymmetry.cn0": [0.0001, 0.00029, 0.0006], "asymmetry.cm0": [0.0, 0.0, 0.0]})
    run = sixdof.integrate(batch, 1)
    atmosphere = ExponentialAtmosphere(0.0023769, 23500.0)
    for h, last in zip(run.history, run.last_step):
        h = h[: last + 1]
        qbar = 0.5 * atmosphere.density(h[:, six.H_AUX + six.A_H]) * np.sum(h[:, six.H_VELOCITY] ** 2, 1)
        k = int(np.argmax(qbar))
        peak = k + 0.5 * (qbar[k - 1] - qbar[k + 1]) / (qbar[k - 1] - 2.0 * qbar[k] + qbar[k + 1])
        assert abs(peak * run.step_s - flight_conditions(batch).max_q_time_s()[0]) < 0.05


def test_simulate_gives_the_history_and_outcome_of_the_batch_run(reference):
    batch = make_batch(reference, {"asymmetry.cn0": [0.0001, 0.0006]})
    history, outcome = sixdof.simulate(batch, 1)
    assert list(history.columns) == list(analytical.simulate(batch, 1)[0].columns)
    pd.testing.assert_series_equal(outcome, sixdof.outcomes(batch).iloc[1], check_names=False)
    every = reference.numerics.roll_step_s  # the history's stride
    assert history["p_rad_s"].iloc[int(round(outcome["t_max_q_s"] / every))] == pytest.approx(outcome["p_max_q_rad_s"], abs=1e-12)


def test_run_ending_before_max_q_takes_max_q_at_its_end(reference):
    """End altitude above the max-q altitude: as in the analytical program, 'max q' is the last
    step, and the figures there are those of the last state."""
    config = reference.model_copy(update={"numerics": reference.numerics.model_copy(update={"end_altitude_ft": 60000.0})})
    batch = make_batch(config, {"asymmetry.cn0": [0.0006]})
    history, outcome = sixdof.simulate(batch)
    result = sixdof.run(batch, keep_history=True)
    step = config.numerics.roll_step_s  # the analytical program's, and the history's, resolution in time
    assert result.t_max_q_s[0] == pytest.approx(analytical.outcomes(batch)["t_max_q_s"][0], abs=step)
    assert result.t_max_q_s[0] == pytest.approx(history["t_s"].iloc[-1], abs=step)
    assert result.p_max_q_rad_s[0] == result.p_history[0, -1] == outcome["p_max_q_rad_s"]


# --- the batched kernel ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def mixed():
    """Ten unlike vehicles in one batch: the Mach-table vehicle on the spherical earth, each with
    its own trim moments, c.g. offset (Y and Z), products of inertia, roll damping, roll rate of
    either sign, flight-path angle and scale height, so that they fly different trajectories
    and atmospheres, and the steep ones end (at 45,000 ft) before max q."""
    config = load(VehicleConfig, CONFIGS / "reference-1969-mach.yaml",
                  ["earth={model: spherical}", "numerics.end_altitude_ft=45000", "mass.yaw_inertia_slug_ft2=2.8",
                   "numerics.sixdof_step_s=0.002"])  # fmt: skip (a short step: runs of unlike length)
    rng = np.random.default_rng(3)
    n = 10
    columns = {
        "asymmetry.cn0": rng.normal(0.0, 4e-4, n), "asymmetry.cm0": rng.normal(0.0, 3e-4, n),
        "asymmetry.cg_offset_y_ft": rng.uniform(-0.004, 0.004, n), "asymmetry.cg_offset_z_ft": rng.uniform(-0.004, 0.004, n),
        "mass.product_xy_slug_ft2": rng.normal(0.0, 0.003, n), "mass.product_xz_slug_ft2": rng.normal(0.0, 0.003, n),
        "aero.table.2.clp_per_rad": -rng.uniform(0.0, 0.05, n),
        "entry.roll_rate_rad_s": rng.choice([-1.0, 1.0], n) * rng.uniform(5.0, 30.0, n),
        "entry.flight_path_angle_deg": rng.choice([-10.0, -32.0, -50.0], n),
        "atmosphere.scale_height_ft": rng.choice([22000.0, 23500.0], n),
    }  # fmt: skip
    return make_batch(config, columns)


def flown(batch, index=None):
    """integrate() of the vehicles `index` of the batch (all by default), history every 50 steps."""
    part = batch if index is None else batch.take(np.asarray(index))
    run = sixdof.integrate(part, 50)
    return run.obs, run.last_step, run.max_q_step, run.history


def test_a_vehicle_flies_alike_in_any_block_and_on_any_number_of_threads(mixed):
    """Each vehicle's figures, last step, max-q step and history are the same, to the bit, in the
    whole batch on two threads (blocks of 5), on one (a block of 10), in reverse order, and
    alone (a block of 1: no vector lanes at all)."""
    together = flown(mixed)
    assert len(set(together[1])) == mixed.n  # runs of unlike length
    with numba_threads(1):
        one_thread = flown(mixed)
    backwards = flown(mixed, np.arange(mixed.n)[::-1])
    for a, b in zip(together, one_thread):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(together, backwards):
        np.testing.assert_array_equal(a[..., ::-1] if a.ndim == 2 else a[::-1], b)
    for v in range(mixed.n):
        alone = flown(mixed, [v])
        np.testing.assert_array_equal(together[0][:, v], alone[0][:, 0])
        assert (together[1][v], together[2][v]) == (alone[1][0], alone[2][0])
        np.testing.assert_array_equal(together[3][v, : alone[3].shape[1]], alone[3][0])
        assert not together[3][v, alone[3].shape[1] :].any()  # nothing written after its end


def test_runs_ending_before_max_q_are_those_with_max_q_at_their_end(mixed):
    """A vehicle whose run ends before its max-q step takes max q at its last step in the same
    pass: the figures are those of a run given that step as its max q."""
    state0, vehicles, aero, table = sixdof.inputs(mixed)
    numerics = mixed.config.numerics
    common = (state0, vehicles, aero, table, earth_of(mixed), numerics.sixdof_step_s, numerics.max_time_s,
              numerics.end_altitude_ft)  # fmt: skip
    given_steps = np.full(mixed.n, 10**9)
    first = six.integrate_sixdof(*common, given_steps, 0.9)
    assert np.array_equal(first.max_q_step, first.last_step)
    again = six.integrate_sixdof(*common, first.last_step, 0.9)
    np.testing.assert_array_equal(first.obs, again.obs)
    short = sixdof.integrate(mixed).max_q_step
    assert 0 < np.sum(short == first.last_step) < mixed.n  # some vehicles end before max q, some after


def test_derivative_gives_the_conditions_the_run_recorded(mixed):
    """derivative() at states of a history: the flight conditions recorded with them."""
    run = sixdof.integrate(mixed, 50)
    states = run.history[:, 7, six.H_STATE : six.H_STATE + six.N_STATE]
    _, aux = six.derivative(states, *sixdof.inputs(mixed)[1:], earth_of(mixed))
    np.testing.assert_array_equal(aux, run.history[:, 7, six.H_CONDITIONS])
