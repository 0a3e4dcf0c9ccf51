"""The linear-dynamic roll model: linear theory at frozen flight conditions, symmetries, the
entry state, step convergence and stability, batch invariance, and agreement with the 6-DOF."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tolerance.models import linear, sixdof
from tolerance.models.batch import flight_conditions, make_batch, roll_vehicles
from tolerance.physics import linear as kernel
from tolerance.physics.linear_constants import entry_angular_state
from tolerance.physics import sixdof as six
from tolerance.physics import trim
from tolerance.physics.offset_frame import turn_about_x
from tolerance.physics.trajectory import FlightConditions
from tolerance.reproduction import CHECK_CASES
from tolerance.specs.loading import SpecError

from .test_sixdof import fitted_exponents, rotation, with_step

RHO, SPEED = 6.1e-4, 12000.0  # about max q of the reference entry (q = 43,900 psf)


@pytest.fixture(scope="module")
def flight(reference):
    return flight_conditions(make_batch(reference))


def with_linear_step(config, step_s):
    return config.model_copy(update={"numerics": config.numerics.model_copy(update={"linear_step_s": step_s})})


def histories(config, columns, flight=None):
    """(n, n_steps + 1, N_HIST) histories of a batch with per-vehicle columns (path -> list)."""
    return linear.run(make_batch(config, columns), keep_history=True, flight=flight).run.history


def frozen_flight(config, time_s, step_s=0.05, **coefficients):
    """FlightConditions held at RHO and SPEED for time_s, the reference coefficients unless given."""
    row = config.aero.table[0]
    values = {"ca": row.ca, "cna": row.cna_per_rad, "cma": row.cma_per_rad, "cmq": row.cmq_per_rad, "clp": 0.0, "cl0": 0.0,
              **coefficients}  # fmt: skip
    n = int(round(time_s / step_s)) + 1
    full = {k: np.full((1, n), float(v)) for k, v in values.items()}
    return FlightConditions(step_s=step_s, h_ft=np.full((1, n), 32000.0), v_ft_s=np.full((1, n), SPEED), gamma_rad=np.zeros((1, n)),
                            rho_slug_ft3=np.full((1, n), RHO), q_psf=np.full((1, n), 0.5 * RHO * SPEED**2),
                            mach=np.full((1, n), 12.0), last=np.array([n - 1]), **full)  # fmt: skip


def theory(config, p, ca=0.0, cna=None, cmq=None, cm0=0.0, cn0=0.0):
    """G1, G2, G3 of Eq. 1 (Eqs. 2-7) at the frozen conditions, with the product a b of the
    damping terms that Eq. 1 drops (the linear model keeps it) and the lift slope C_N_alpha - C_A."""
    m, row = config.mass, config.aero.table[0]
    cna, cmq = row.cna_per_rad if cna is None else cna, row.cmq_per_rad if cmq is None else cmq
    q, s, d = 0.5 * RHO * SPEED**2, m.reference_area_ft2, m.reference_length_ft
    i_prime, ratio = m.pitch_inertia_slug_ft2 / (q * s * d), m.roll_inertia_slug_ft2 / m.pitch_inertia_slug_ft2
    a, b = (cna - ca) * q * s / (m.mass_slug * SPEED), cmq * d / (2.0 * SPEED * i_prime)
    g1 = a - b + 1j * p * (2.0 - ratio)
    g2 = row.cma_per_rad / i_prime + p * p * (1.0 - ratio) - 1j * p * (a * (1.0 - ratio) - b) + a * b
    return g1, g2, (-cn0 + 1j * cm0) / i_prime


def fly_frozen(config, p, time_s, step_s, cm0=0.0, cn0=0.0, disturbed=1.0, **coefficients):
    """delta(t) = beta + i alpha every step, no c.g. offset (p stays p); the reference entry's
    alpha_i and r_i times `disturbed` (0: none)."""
    cfg = with_linear_step(config, step_s)
    entry = {"entry.alpha_deg": [disturbed * config.entry.alpha_deg], "entry.yaw_rate_rad_s": [disturbed * config.entry.yaw_rate_rad_s]}
    batch = make_batch(cfg, {"entry.roll_rate_rad_s": [p], "asymmetry.cg_offset_y_ft": [0.0], "asymmetry.cm0": [cm0],
                             "asymmetry.cn0": [cn0], **entry})  # fmt: skip
    h = linear.run(batch, keep_history=True, flight=frozen_flight(cfg, time_s, **coefficients)).run.history[0]
    assert np.all(h[:, kernel.H_P] == p)
    return h[:, kernel.H_BETA] + 1j * h[:, kernel.H_ALPHA]


# --- frozen flight conditions: linear theory (Eqs. 1-10) -----------------------------------------


@pytest.mark.parametrize("p", [0.0, 20.0, 41.0, 80.0])
def test_frozen_motion_has_the_exponents_of_eq_1(reference, p):
    """The small free motion is two modes exp(s t), s the roots of s^2 + G1 s - G2 = 0 (C_A = 0,
    so that the lift slope is C_N_alpha as in Eq. 1), to RK4's own error of (|s| h)^4 / 120
    relative (at 1 ms, 3e-7 for the fastest mode at p_cr). Small: a hundredth of the reference
    entry's disturbance (1e-4 rad), where Eq. L12's kinematics add 3e-9 relative."""
    delta = fly_frozen(reference, p, 1.0, 0.001, disturbed=0.01, ca=0.0)
    g1, g2, _ = theory(reference, p)
    fitted = np.sort_complex(fitted_exponents(delta, 0.001) * 1j) / 1j
    expected = np.sort_complex(np.roots([1.0, g1, -g2]) * 1j) / 1j
    assert np.max(np.abs(fitted - expected) / np.abs(expected)) < 2.0 * (np.max(np.abs(expected)) * 0.001) ** 4 / 120.0


@pytest.mark.parametrize("lam", [0.5, 1.0, 2.0])
@pytest.mark.parametrize("cmq", [0.0, -0.95])
def test_frozen_motion_settles_on_the_rolling_trim(reference, lam, cmq):
    """Held p: delta settles on delta_T = -G3/G2 (Eq. 8); with C_mq = 0 (no product a b) that
    is trim.rolling_trim_alpha/beta, the analytical program's trim, and with C_A the lift slope
    C_N_alpha - C_A and the offset-free trim enter as derived."""
    m = reference.mass
    q = 0.5 * RHO * SPEED**2
    p = lam * trim.critical_roll_rate(-0.0208, q, m.reference_area_ft2, m.reference_length_ft, m.pitch_inertia_slug_ft2,
                                      m.roll_inertia_slug_ft2)  # fmt: skip
    # trim moments small enough (|delta_T| <= 3.4e-5 rad) that Eq. L12 adds < 1e-9 relative
    g1, g2, g3 = theory(reference, p, ca=0.12, cna=6.7, cmq=cmq, cm0=1e-7, cn0=1e-7)
    time_s = 15.0 / -np.max(np.roots([1.0, g1, -g2]).real)  # the transient decays by e^-15
    delta = fly_frozen(reference, p, time_s, 0.002, cm0=1e-7, cn0=1e-7, disturbed=0.0, ca=0.12, cna=6.7, cmq=cmq)
    assert abs(delta[-1] + g3 / g2) < 1e-6 * abs(g3 / g2)
    if cmq == 0.0:
        mu = trim.damping_ratio(RHO, 6.7 - 0.12, 0.0, -0.0208, m.reference_area_ft2, m.reference_length_ft, m.mass_slug,
                                m.pitch_inertia_slug_ft2, m.roll_inertia_slug_ft2)  # fmt: skip
        alpha0, beta0 = trim.nonrolling_trim_alpha(1e-7, -0.0208), trim.nonrolling_trim_beta(1e-7, 0.12, 0.0, -0.0208, 1.0)
        expected = trim.rolling_trim_beta(alpha0, beta0, lam, mu) + 1j * trim.rolling_trim_alpha(alpha0, beta0, lam, mu)
        assert abs(delta[-1] - expected) < 1e-6 * abs(expected)


# --- symmetries and invariants -----------------------------------------------------------------


def test_no_offset_no_roll_torque(reference, flight):
    """Without a c.g. offset nothing rolls the vehicle, whatever its trim moments."""
    h = histories(reference, {"asymmetry.cg_offset_y_ft": [0.0, 0.0], "asymmetry.cn0": [4e-4, 0.0],
                              "asymmetry.cm0": [0.0, -1e-3]}, flight)  # fmt: skip
    assert np.all(h[:, :, kernel.H_P] == 12.56)


def test_offset_trim_cancelled_by_the_yaw_moment(reference, flight):
    """C_n0 = C_A dY / d cancels the axial force's trim at the offset c.g. (C_n0' = 0): with no
    entry disturbance delta stays zero, and so does the roll torque."""
    row, d = reference.aero.table[0], reference.mass.reference_length_ft
    columns = {"asymmetry.cn0": [row.ca * 0.0025 / d], "entry.alpha_deg": [0.0], "entry.yaw_rate_rad_s": [0.0]}
    h = histories(reference, columns, flight)[0]
    assert np.max(np.abs(h[:, kernel.H_ALPHA])) < 1e-15 and np.max(np.abs(h[:, kernel.H_P] - 12.56)) < 1e-12


@settings(max_examples=10, deadline=None)
@given(st.floats(-8e-4, 8e-4), st.floats(-8e-4, 8e-4), st.floats(2.0, 40.0), st.floats(-1.0, 1.0), st.floats(-0.2, 0.2),
       st.floats(-0.2, 0.2))  # fmt: skip
def test_mirror_image_spins_the_other_way(reference, flight, cm0, cn0, p0, alpha_deg, q0, r0):
    """The mirror image in the X-Y plane (alpha, q, p, C_m0 negated; beta, r, C_n0 kept) rolls
    as p(t) -> -p(t), to the last bit."""
    h = histories(reference, {"asymmetry.cm0": [cm0, -cm0], "asymmetry.cn0": [cn0, cn0], "entry.roll_rate_rad_s": [p0, -p0],
                              "entry.alpha_deg": [alpha_deg, -alpha_deg], "entry.pitch_rate_rad_s": [q0, -q0],
                              "entry.yaw_rate_rad_s": [r0, r0]}, flight)  # fmt: skip
    assert np.array_equal(h[0, :, kernel.H_P], -h[1, :, kernel.H_P])
    assert np.array_equal(h[0, :, kernel.H_ALPHA], -h[1, :, kernel.H_ALPHA])


@settings(max_examples=10, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(-8e-4, 8e-4), st.floats(-8e-4, 8e-4), st.floats(-0.2, 0.2), st.floats(-0.2, 0.2))
def test_offset_in_any_direction_is_a_rotation(reference, flight, angle, cm0, cn0, q0, r0):
    """An offset at `angle` from +Y toward +Z, the trim moments and entry rates turned with it,
    rolls as the offset along +Y."""
    c, s = np.cos(angle), np.sin(angle)
    (q1, r1) = turn_about_x(q0, r0, -angle)
    h = histories(reference, {
        "asymmetry.cg_offset_y_ft": [0.0025, 0.0025 * c], "asymmetry.cg_offset_z_ft": [0.0, 0.0025 * s],
        "asymmetry.cm0": [cm0, c * cm0 - s * cn0], "asymmetry.cn0": [cn0, s * cm0 + c * cn0], "entry.alpha_deg": [0.0, 0.0],
        "entry.pitch_rate_rad_s": [q0, q1], "entry.yaw_rate_rad_s": [r0, r1]}, flight)  # fmt: skip
    assert np.allclose(h[0, :, kernel.H_P], h[1, :, kernel.H_P], rtol=1e-9, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.floats(-20, 20), st.floats(-20, 20), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-np.pi, np.pi))
def test_entry_state_is_the_sixdofs(alpha_deg, beta_deg, q0, r0, angle):
    """delta(0), Omega(0) are the 6-DOF's entry incidence (the total angle split along the
    cross-flow, as its aerodynamics measure it) and rates, in the frame of the offset."""
    a, b = np.radians(alpha_deg), np.radians(beta_deg)
    s = six.initial_state(300000.0, 19500.0, np.radians(-30.0), a, b, 10.0, q0, r0, angle)[0]
    u, v, w = rotation(s[None, six.QUATERNION])[0].T @ s[six.VELOCITY]
    v, w = turn_about_x(v, w, angle)
    total = np.arctan2(np.hypot(v, w), u)
    start = entry_angular_state(a, b, q0, r0, angle)
    cross_flow = np.hypot(v, w)
    # |delta| is the total angle and delta lies along the cross-flow (v, w), both said without
    # dividing by |(v, w)|: alpha = beta = 0 (no cross-flow) is a case like any other
    assert np.hypot(start.beta_rad, start.alpha_rad) == pytest.approx(total, abs=1e-12)
    assert (start.beta_rad * cross_flow, start.alpha_rad * cross_flow) == pytest.approx((total * v, total * w), abs=1e-12 * cross_flow)
    assert (start.q_rad_s, start.r_rad_s) == pytest.approx(turn_about_x(q0, r0, angle), abs=1e-15)


# --- numerics ------------------------------------------------------------------------------------

CASES = {"asymmetry.cn0": [0.0001, 0.0006, 0.0, 0.0003], "asymmetry.cm0": [0.0, 0.0, -0.001, 0.0]}


def p_every(config, flight, step_s, every_s):
    """p (n, n_samples) of the CASES at step_s, sampled every every_s."""
    return histories(with_linear_step(config, step_s), CASES, flight)[:, :: int(round(every_s / step_s)), kernel.H_P]


def test_roll_history_converges_at_fourth_order(reference, flight):
    """Halving the step from 20 ms shrinks the change of p(t) about 2^4-fold (RK4), and the
    default step is within 1e-3 rad/s of half of it throughout the entry."""
    p = [p_every(reference, flight, dt, 0.02) for dt in (0.02, 0.01, 0.005)]
    n = min(x.shape[1] for x in p)
    coarse, fine = (np.max(np.abs(a[:, :n] - b[:, :n]), axis=1) for a, b in ((p[0], p[1]), (p[1], p[2])))
    assert np.all((8.0 < coarse / fine) & (coarse / fine < 32.0))
    default = reference.numerics.linear_step_s
    at_default, halved = (p_every(reference, flight, dt, default) for dt in (default, default / 2))
    n = min(at_default.shape[1], halved.shape[1])
    assert np.max(np.abs(at_default[:, :n] - halved[:, :n])) < 1e-3


def test_a_step_beyond_rk4_stability_is_refused(reference, flight):
    """Before a run: the largest stable step is RK4's limit over the fastest mode with roll
    rates up to twice the highest p_cr; a longer one is refused naming the field and that step,
    and just inside it RK4 stays finite. After a run: a vehicle that rolled up beyond that
    (C_n0 = 0.03 reaches 100 rad/s) is refused too, rather than given a diverged history."""
    vehicles = roll_vehicles(make_batch(reference))
    largest = kernel.RK4_LIMIT / float(kernel.fastest_frequency(kernel.peak_stiffness(flight, vehicles.traj), vehicles)[0])
    assert 0.015 < largest < 0.03
    with pytest.raises(SpecError, match=rf"numerics\.linear_step_s.*at most {largest:.4g} s"):
        linear.outcomes(make_batch(with_linear_step(reference, 1.05 * largest)), flight)
    inside = with_linear_step(reference, 0.98 * largest)
    table = linear.outcomes(make_batch(inside, CASES), flight)
    assert np.all(np.isfinite(table["p_max_q_rad_s"]))
    with pytest.raises(SpecError, match=r"numerics\.linear_step_s.*roll rate a vehicle reached"):
        linear.outcomes(make_batch(inside, {"asymmetry.cn0": [0.03]}), flight)
    assert linear.outcomes(make_batch(reference, {"asymmetry.cn0": [0.03]}), flight)["p_max_q_rad_s"].iloc[0] > 90.0
    # a trim moment no re-entry vehicle has, which no step holds: the tolerances are named first
    with pytest.raises(SpecError, match=r"the run diverged; check the tolerances' ranges.*or choose a shorter step"):
        linear.outcomes(make_batch(reference, {"asymmetry.cn0": [1e300]}), flight)


# --- batches -----------------------------------------------------------------------------------


def test_results_do_not_depend_on_the_rest_of_the_batch(reference, flight):
    rng = np.random.default_rng(7)
    n = 300
    cols = {"asymmetry.cn0": rng.normal(0, 3e-4, n), "asymmetry.cm0": rng.normal(0, 3e-4, n),
            "entry.roll_rate_rad_s": rng.uniform(-20, 20, n)}  # fmt: skip
    whole = linear.outcomes(make_batch(reference, cols), flight)
    perm = rng.permutation(n)[:77]
    part = linear.outcomes(make_batch(reference, {k: v[perm] for k, v in cols.items()}), flight)
    pd.testing.assert_frame_equal(whole.iloc[perm].reset_index(drop=True), part, check_exact=True)


def test_vehicles_on_their_own_trajectories_share_a_block(reference):
    """Vehicles of different masses and entry speeds read their own trajectory rows in one
    block, and each gets what it gets alone."""
    cols = {"mass.mass_slug": np.array([2.704929, 2.9, 2.5, 2.704929]), "entry.velocity_ft_s": np.array([19500.0, 19000.0, 20000.0, 19500.0]),
            "asymmetry.cn0": np.full(4, 3e-4)}  # fmt: skip
    together = linear.outcomes(make_batch(reference, cols))
    for i in range(4):
        alone = linear.outcomes(make_batch(reference, {k: v[i : i + 1] for k, v in cols.items()}))
        pd.testing.assert_frame_equal(together.iloc[i : i + 1].reset_index(drop=True), alone, check_exact=True)
    assert together["t_max_q_s"].nunique() == 3


# --- the 6-DOF -------------------------------------------------------------------------------


def test_agrees_with_the_sixdof_on_the_model_table(reference):
    """The README's model-table cases: p at max q within 3 % (or 1 rad/s), max load factor
    within 10 % (or 1 g), and the same class; each case is away from a class boundary of
    either model (its asymmetry 5 % smaller or larger leaves the class alone)."""
    cases = pd.DataFrame([{k: f * v for k, v in case.items()} for case in CHECK_CASES for f in (0.95, 1.0, 1.05)])
    batch = make_batch(reference, {k: cases[k].to_numpy() for k in cases})
    lin, rigid = linear.outcomes(batch), sixdof.outcomes(batch)
    assert list(lin.columns) == list(rigid.columns)
    for table in (lin, rigid):
        assert np.all(table["roll_class"].to_numpy().reshape(-1, 3) == table["roll_class"].to_numpy()[1::3, None])
    lin, rigid = lin.iloc[1::3], rigid.iloc[1::3]
    dp = np.abs(lin["p_max_q_rad_s"] - rigid["p_max_q_rad_s"])
    assert np.all((dp < 0.03 * np.abs(rigid["p_max_q_rad_s"])) | (dp < 1.0))
    dg = np.abs(lin["max_load_factor_g"] - rigid["max_load_factor_g"])
    assert np.all((dg < 0.1 * rigid["max_load_factor_g"]) | (dg < 1.0))
    assert list(lin["roll_class"]) == list(rigid["roll_class"])


def test_simulate_gives_the_history_columns_of_the_other_models(reference):
    history, outcome = linear.simulate(make_batch(reference, {"asymmetry.cn0": [0.0006]}))
    other, _ = sixdof.simulate(make_batch(with_step(reference, 0.002), {"asymmetry.cn0": [0.0006]}))
    assert list(history.columns) == list(other.columns)
    assert history["t_s"].diff().iloc[1:].to_numpy() == pytest.approx(reference.numerics.roll_step_s)
    at_max_q = history.iloc[int(round(outcome["t_max_q_s"] / reference.numerics.roll_step_s))]
    assert at_max_q["p_rad_s"] == pytest.approx(outcome["p_max_q_rad_s"], rel=1e-12)
    assert history["g_n"].max() <= outcome["max_load_factor_g"]
    assert history["lambda"].to_numpy() == pytest.approx((history["p_rad_s"] / history["p_cr_rad_s"]).to_numpy())
