"""The analytical roll program: symmetries, frame rotation, batch invariance, and RK4 against
an independent adaptive integration of the same equation."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from tolerance.models import analytical
from tolerance.models import batch as batch_module
from tolerance.models.batch import flight_conditions, make_batch, point_masses_of, roll_vehicles
from tolerance.physics import trim
from tolerance.physics.offset_frame import rotate_to_offset_frame
from tolerance.physics.roll import integrate_roll
from tolerance.physics.roll_fused import integrate_roll_fused


@pytest.fixture(scope="module")
def flight(reference):
    return analytical.run(make_batch(reference)).flight


def p_history(config, flight, columns):
    batch = make_batch(config, columns)
    return integrate_roll(flight, roll_vehicles(batch), config.classifier.lock_floor, keep_history=True)


def test_no_offset_no_roll_torque(reference, flight):
    result = p_history(reference, flight, {"asymmetry.cg_offset_y_ft": [0.0], "asymmetry.cn0": [0.0004]})
    assert np.all(result.p_history == 12.56)


@settings(max_examples=12, deadline=None)
@given(st.floats(-8e-4, 8e-4), st.floats(-8e-4, 8e-4), st.floats(2.0, 40.0))
def test_mirror_image_spins_the_other_way(reference, flight, cm0, cn0, p0):
    """(p_i, C_m0) -> (-p_i, -C_m0) gives p(t) -> -p(t): the in-plane drive raises |p| either way."""
    r = p_history(reference, flight, {"asymmetry.cm0": [cm0, -cm0], "asymmetry.cn0": [cn0, cn0],
                                      "entry.roll_rate_rad_s": [p0, -p0]})  # fmt: skip
    assert np.array_equal(r.p_history[0], -r.p_history[1])


@settings(max_examples=10, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(-8e-4, 8e-4), st.floats(-8e-4, 8e-4))
def test_offset_in_any_direction_is_a_rotation(reference, flight, angle, cm0, cn0):
    """An offset at `angle` from +Y toward +Z with the trim moments turned with it rolls
    exactly as the offset along +Y (the paper: 'a simple rotation of the axes')."""
    c, s = np.cos(angle), np.sin(angle)
    r = p_history(reference, flight, {
        "asymmetry.cg_offset_y_ft": [0.0025, 0.0025 * c], "asymmetry.cg_offset_z_ft": [0.0, 0.0025 * s],
        "asymmetry.cm0": [cm0, c * cm0 - s * cn0], "asymmetry.cn0": [cn0, s * cm0 + c * cn0]})  # fmt: skip
    assert np.allclose(r.p_history[0], r.p_history[1], rtol=1e-9, atol=1e-9)


def test_rotation_round_trip():
    offset, cm0, cn0 = rotate_to_offset_frame(0.0, 0.003, 1e-4, 2e-4)  # offset along +Z
    assert offset == pytest.approx(0.003)
    assert (cm0, cn0) == pytest.approx((2e-4, -1e-4))


def test_results_do_not_depend_on_the_rest_of_the_batch(reference, flight):
    rng = np.random.default_rng(7)
    n = 1500
    cols = {"asymmetry.cn0": rng.normal(0, 3e-4, n), "asymmetry.cm0": rng.normal(0, 3e-4, n),
            "entry.roll_rate_rad_s": rng.uniform(5, 20, n)}  # fmt: skip
    whole = analytical.outcomes(make_batch(reference, cols), flight)
    perm = rng.permutation(n)[:700]
    part = analytical.outcomes(make_batch(reference, {k: v[perm] for k, v in cols.items()}), flight)
    assert whole.iloc[perm].reset_index(drop=True).equals(part)


def test_vehicles_with_their_own_mass_properties(reference, flight):
    """Blocks of unequal inertia take the per-vehicle path; each equals its run alone."""
    inertia = np.array([2.705263, 2.9, 2.5, 2.705263])
    mixed = p_history(reference, flight, {"mass.pitch_inertia_slug_ft2": inertia, "asymmetry.cn0": np.full(4, 3e-4)})
    for i, value in enumerate(inertia):
        alone = p_history(reference, flight, {"mass.pitch_inertia_slug_ft2": [value], "asymmetry.cn0": [3e-4]})
        assert np.array_equal(mixed.p_history[i], alone.p_history[0])


def test_trajectory_computed_once_per_distinct_vehicle(reference):
    same = make_batch(reference, {"asymmetry.cn0": np.linspace(0, 1e-3, 50)})
    assert same.trajectory_groups[0].size == 1
    two = make_batch(reference, {"mass.mass_slug": np.repeat([2.7, 3.0], 25)})
    assert two.trajectory_groups[0].size == 2


def test_rk4_agrees_with_adaptive_integration(reference, flight):
    """The kernel's RK4 on the half-step grid against scipy's DOP853 on splines of the same
    flight conditions, away from the sensitive band (C_n0 = 0.0006)."""
    cn0 = 6e-4
    result = p_history(reference, flight, {"asymmetry.cn0": [cn0]})
    m = reference.mass
    row = reference.aero.table[0]
    t = flight.t_s[: flight.last[0] + 1]
    q = CubicSpline(t, flight.q_psf[0, : t.size])
    rho = CubicSpline(t, flight.rho_slug_ft3[0, : t.size])
    args = (m.reference_area_ft2, m.reference_length_ft, m.pitch_inertia_slug_ft2, m.roll_inertia_slug_ft2)

    def rate(time, p):
        pcr = trim.critical_roll_rate(row.cma_per_rad, q(time), *args)
        mu = trim.damping_ratio(rho(time), row.cna_per_rad, row.cmq_per_rad, row.cma_per_rad, m.reference_area_ft2,
                                m.reference_length_ft, m.mass_slug, m.pitch_inertia_slug_ft2, m.roll_inertia_slug_ft2)  # fmt: skip
        a0 = trim.nonrolling_trim_alpha(0.0, row.cma_per_rad)
        b0 = trim.nonrolling_trim_beta(cn0, row.ca, 0.0025, row.cma_per_rad, m.reference_length_ft)
        alpha_t = trim.rolling_trim_alpha(a0, b0, p / pcr, mu)
        return trim.roll_acceleration(alpha_t, row.cna_per_rad, 0.0025, q(time), m.reference_area_ft2, m.roll_inertia_slug_ft2)

    t_eval = np.arange(result.p_history.shape[1]) * result.step_s
    ref = solve_ivp(rate, (0, t_eval[-1]), [12.56], method="DOP853", rtol=1e-10, atol=1e-10, t_eval=t_eval)
    assert np.allclose(result.p_history[0], ref.y[0], rtol=2e-4, atol=1e-3)


def test_rk4_fourth_order_convergence(reference):
    """Halving the step cuts the change of p at max q by about 2^4 (RK4), and at the default
    step the change is far below anything the classifier could see."""
    values = []
    for step in (0.2, 0.1, 0.05, 0.025):
        cfg = reference.model_copy(update={"numerics": reference.numerics.model_copy(update={"roll_step_s": step})})
        values.append(analytical.outcomes(make_batch(cfg, {"asymmetry.cn0": [6e-4]}))["p_max_q_rad_s"].iloc[0])
    changes = np.abs(np.diff(values))
    assert np.all((changes[:-1] / changes[1:] > 8.0) & (changes[:-1] / changes[1:] < 32.0))
    assert changes[0] / abs(values[-1]) < 1e-7  # 0.2 s (the default) against 0.1 s


@pytest.mark.parametrize("fused_below", [0, batch_module.FUSED_BELOW], ids=["stored-in-pieces", "fused"])
def test_many_trajectories_give_what_each_gives_alone(reference, monkeypatch, fused_below):
    """A batch of distinct trajectories, flown in pieces of MAX_TRAJECTORIES on stored flight
    conditions or each integrated with its roll, gives per vehicle what it gives alone (the
    pieces reassembled in input order)."""
    rng = np.random.default_rng(3)
    n = 9
    cols = {"mass.mass_slug": rng.uniform(2.5, 2.9, n), "asymmetry.cn0": rng.normal(3e-4, 1e-4, n)}
    monkeypatch.setattr(analytical, "MAX_TRAJECTORIES", 4)
    monkeypatch.setattr(batch_module, "FUSED_BELOW", fused_below)
    together = analytical.outcomes(make_batch(reference, cols))
    for i in range(n):
        alone = analytical.outcomes(make_batch(reference, {k: v[i : i + 1] for k, v in cols.items()}))
        pd.testing.assert_frame_equal(together.iloc[i : i + 1].reset_index(drop=True), alone)


def test_evaluator_reuses_the_trajectory_only_when_it_is_the_configs(reference):
    """A batch of one trajectory group that is not the config's own gets its own trajectory."""
    from tolerance.models import evaluator

    heavier = make_batch(reference, {"mass.mass_slug": [4.0, 4.0], "asymmetry.cn0": [3e-4, 3e-4]})
    assert heavier.trajectory_groups[0].size == 1 and not heavier.on_base_trajectory
    pd.testing.assert_frame_equal(evaluator("analytical", reference)(heavier), analytical.outcomes(heavier))
    same = make_batch(reference, {"asymmetry.cn0": [3e-4]})
    assert same.on_base_trajectory


def test_roll_damping_alone_decays_the_roll_rate(reference):
    """No c.g. offset, C_lp < 0: p_dot = [C_lp d^2 q S / (2 V I_x)] p, so ln p is the integral
    of that rate (Simpson's rule on the half-step grid, against the kernel's RK4)."""
    from scipy.integrate import cumulative_simpson

    cfg = reference.model_copy(update={"aero": reference.aero.model_copy(
        update={"table": [reference.aero.table[0].model_copy(update={"clp_per_rad": -0.02})]}),
        "numerics": reference.numerics.model_copy(update={"roll_step_s": 0.025})})  # fmt: skip
    f, _, result = analytical.run(make_batch(cfg, {"asymmetry.cg_offset_y_ft": [0.0]}), keep_history=True)
    m = cfg.mass
    t = f.t_s[: f.last[0] + 1]
    rate = trim.roll_damping_rate(-0.02, m.reference_length_ft, f.v_ft_s[0, : t.size], f.q_psf[0, : t.size],
                                  m.reference_area_ft2, m.roll_inertia_slug_ft2)  # fmt: skip
    log_expected = np.log(12.56) + cumulative_simpson(rate, x=t, initial=0.0)[::2]
    p = result.p_history[0]
    assert p[-1] < 0.5 * p[0]  # it does damp
    # through max q, where the classifier looks (p has fallen by e^8; later the damping rate
    # reaches 3 /s and p ~ 1e-12)
    through = int(result.t_max_q_s[0] / result.step_s) + 1
    assert np.allclose(np.log(p[:through]), log_expected[:through], rtol=0, atol=1e-6)


def test_vehicles_that_differ_in_aero_slopes_share_their_point_mass_trajectory(reference):
    """A tolerance on C_N_alpha leaves the trajectory alone: it is integrated once, and each
    vehicle's outcome is what it gets alone."""
    cna = np.array([0.6, 0.67, 0.75])
    batch = make_batch(reference, {"aero.table.0.cna_per_rad": cna, "asymmetry.cn0": np.full(3, 3e-4)})
    assert batch.trajectory_groups[0].size == 3 and batch.point_mass_groups[0].size == 1
    together = analytical.outcomes(batch)
    for i in range(3):
        alone = analytical.outcomes(batch.take(np.array([i])))
        pd.testing.assert_frame_equal(together.iloc[i : i + 1].reset_index(drop=True), alone)
    assert together["p_cr_max_q_rad_s"].nunique() == 1  # p_cr does not depend on C_N_alpha
    assert together["delta_p_max_q_rad_s"].nunique() == 3


def test_trajectories_that_each_differ_keep_their_vehicles_order(reference):
    """Every vehicle its own C_m_alpha scale and entry speed: its trajectory groups sort by the
    scale first, its point-mass groups by the speed alone; each vehicle still flies its own
    flight conditions on the stored path (what it gets alone). The flight conditions came back
    in the point-mass groups' order before, and the 6-DOF took its max q from them."""
    rng = np.random.default_rng(22)
    n = 12
    batch = make_batch(reference, {"aero.scale.cma": rng.normal(1.0, 0.05, n), "entry.velocity_ft_s": rng.normal(19500, 100, n),
                                   "asymmetry.cn0": np.full(n, 2.5e-4)})  # fmt: skip
    assert not np.array_equal(batch.point_mass_groups[1], np.arange(n))  # the orders differ
    together = analytical.outcome_table(batch, analytical.run(batch).result)
    for i in range(n):
        alone = analytical.outcomes(batch.take(np.array([i])))
        pd.testing.assert_frame_equal(together.iloc[i : i + 1].reset_index(drop=True), alone)


FIELDS = ("first_resonance_s", "dwell_s", "min_ratio", "sign_change", "p_max_q_rad_s", "p_cr_max_q_rad_s",
          "max_load_factor_g", "t_max_q_s")  # fmt: skip


@pytest.mark.parametrize(
    "overrides",
    [[], ["numerics.max_time_s=20"], ["numerics.max_time_s=20.1"], ["earth={model: spherical}", "atmosphere={model: us1976}"]],
    ids=["reference", "max-q-at-an-even-last-sample", "at-an-odd-one", "spherical-us1976"],
)
def test_fused_kernel_gives_the_stored_kernels_figures_bit_for_bit(overrides):
    """Each vehicle's own trajectory integrated alongside its roll (nothing stored, max q not
    known in advance) against the same on stored flight conditions: the same figures, to the
    bit, including where max q is the last sample (the entry cut short by max_time_s)."""
    from tolerance.specs import VehicleConfig, load

    from ..conftest import CONFIGS

    config = load(VehicleConfig, CONFIGS / "reference-1969-mach.yaml", overrides)
    rng = np.random.default_rng(11)
    n = 300
    batch = make_batch(config, {"mass.mass_slug": rng.normal(2.7, 0.02, n), "entry.velocity_ft_s": rng.normal(19500, 100, n),
                                "aero.scale.cma": rng.normal(1.0, 0.05, n), "asymmetry.cn0": rng.normal(2.5e-4, 1e-4, n),
                                "asymmetry.cm0": rng.normal(0, 2e-4, n), "entry.roll_rate_rad_s": rng.uniform(5, 20, n)})  # fmt: skip
    lock = config.classifier.lock_floor
    stored = integrate_roll(flight_conditions(batch), roll_vehicles(batch), lock)
    fused = integrate_roll_fused(point_masses_of(batch, np.arange(n)), roll_vehicles(batch), lock)
    for name in FIELDS:
        assert np.array_equal(getattr(stored, name), getattr(fused, name), equal_nan=True), name
    if "numerics.max_time_s=20" in overrides:
        assert np.all(stored.t_max_q_s == 20.0)  # q still rising when the run stops


def test_scaling_c_m_alpha_scales_p_cr_by_its_square_root(reference):
    """aero.scale.cma = s leaves the trajectory alone and multiplies p_cr by sqrt(s) (Eq. 18)."""
    scale = np.array([1.0, 0.81, 1.21])
    table = analytical.outcomes(make_batch(reference, {"aero.scale.cma": scale, "asymmetry.cn0": np.full(3, 2e-4)}))
    assert table["t_max_q_s"].nunique() == 1
    assert np.allclose(table["p_cr_max_q_rad_s"], np.sqrt(scale) * table["p_cr_max_q_rad_s"].iloc[0], rtol=1e-14)


def test_a_scale_on_a_column_flies_as_the_table_scaled_row_by_row():
    """aero.scale.ca = 1.1 gives what a table with every C_A times 1.1 gives, to the bit; and
    the 6-DOF's tables carry the scale too."""
    from tolerance.models import sixdof
    from tolerance.specs import VehicleConfig, load

    from ..conftest import CONFIGS

    config = load(VehicleConfig, CONFIGS / "reference-1969-mach.yaml", [])
    rows = [row.model_copy(update={"ca": row.ca * 1.1}) for row in config.aero.table]
    scaled = config.model_copy(update={"aero": config.aero.model_copy(update={"table": rows})})
    by_factor = make_batch(config, {"aero.scale.ca": [1.1]})
    pd.testing.assert_frame_equal(analytical.outcomes(by_factor), analytical.outcomes(make_batch(scaled)))
    assert np.array_equal(sixdof.inputs(by_factor)[2].ca, sixdof.inputs(make_batch(scaled))[2].ca)


def test_the_kernels_p_cr_is_eq_18_at_the_max_q_sample(reference):
    """The kernels factor Eq. 18 into a per-vehicle and a per-sample part: the p_cr they report
    at max q is trim.critical_roll_rate there, to rounding, for vehicles of their own inertias."""
    inertia, roll_inertia = np.array([2.5, 2.705263, 3.1]), np.array([0.30, 0.3163414, 0.35])
    batch = make_batch(reference, {"mass.pitch_inertia_slug_ft2": inertia, "mass.roll_inertia_slug_ft2": roll_inertia,
                                   "aero.scale.cma": np.array([0.9, 1.0, 1.1])})  # fmt: skip
    flight, _, result = analytical.run(batch)
    i = np.rint(result.t_max_q_s / flight.step_s).astype(int)
    rows = batch.trajectory_groups[1]
    m = reference.mass
    expected = trim.critical_roll_rate(flight.cma[rows, i], flight.q_psf[rows, i], m.reference_area_ft2, m.reference_length_ft,
                                       inertia, roll_inertia)  # fmt: skip
    assert np.allclose(result.p_cr_max_q_rad_s, expected, rtol=1e-14, atol=0)


def test_a_vehicle_of_its_own_trajectory_does_not_depend_on_its_batch():
    """Every vehicle its own entry speed (so the batch's tables span what its fastest needs):
    each one's outcome row, to the bit, is what it gives alone."""
    from tolerance.specs import VehicleConfig, load

    from ..conftest import CONFIGS

    config = load(VehicleConfig, CONFIGS / "reference-1969-mach.yaml", [])
    rng = np.random.default_rng(8)
    n = 12
    batch = make_batch(config, {"entry.velocity_ft_s": rng.uniform(17000, 24000, n), "asymmetry.cn0": rng.normal(2.5e-4, 1e-4, n),
                                "entry.roll_rate_rad_s": rng.uniform(5, 30, n)})  # fmt: skip
    together = analytical.outcomes(batch)
    for i in range(n):
        pd.testing.assert_frame_equal(together.iloc[i : i + 1].reset_index(drop=True), analytical.outcomes(batch.take(np.array([i]))))


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 700), n_traj=st.integers(1, 3), kinds=st.integers(1, 3), seed=st.integers(0, 2**16))
def test_blocks_share_a_max_q_step_and_say_which_share_all(n, n_traj, kinds, seed):
    """roll._blocks: lexsort's order (by max-q step, trajectory, mass properties), cut into
    blocks of at most BLOCK with one max-q step each; `same` where every vehicle of the block
    has its first one's trajectory and mass properties (the definition, vehicle by vehicle)."""
    from tolerance.physics import roll, roll_terms
    from tolerance.physics.offset_frame import N_VEHICLE, WEIGHT

    rng = np.random.default_rng(seed)
    traj, max_q = rng.integers(0, n_traj, n), rng.integers(10, 10 + n_traj, n_traj)
    per_vehicle = rng.normal(size=(N_VEHICLE, n))
    per_vehicle[: WEIGHT + 1] = rng.integers(0, kinds, n)  # a few distinct sets of mass properties
    order, lo, hi, same = roll._blocks(traj, max_q, per_vehicle)
    np.testing.assert_array_equal(order, np.lexsort((*per_vehicle[WEIGHT::-1], traj, max_q[traj])))
    assert lo[0] == 0 and hi[-1] == n and np.all(lo[1:] == hi[:-1]) and np.all(hi - lo <= roll_terms.BLOCK)
    props = np.vstack([traj, per_vehicle[: WEIGHT + 1]])[:, order]
    for a, b, s in zip(lo, hi, same):
        assert np.unique(max_q[traj[order[a:b]]]).size == 1
        assert s == np.all(props[:, a:b] == props[:, a : a + 1])
