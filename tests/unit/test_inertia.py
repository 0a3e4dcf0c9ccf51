"""Products of inertia (a principal-axis tilt) and unequal transverse inertias: the tensor from a
tilt, the checks a tensor passes, and the terms they add to the linear model and the analytical
program (docs/physics.md, "Principal-axis tilt and unequal transverse inertias")."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tolerance.critical import critical_asymmetry
from tolerance.models import analytical, linear, sixdof
from tolerance.models.batch import earth_of, make_batch, roll_vehicles
from tolerance.physics import sixdof as six
from tolerance.physics import trim
from tolerance.physics.inertia import MAX_SMALL_TILT_RAD, inertia_tensor, offset_frame_inertia, tilt_angle, tilt_products
from tolerance.specs import VehicleConfig, load
from tolerance.specs.loading import SpecError

from ..conftest import REFERENCE

OUTCOME_COLUMNS = ["p_max_q_rad_s", "p_cr_max_q_rad_s", "lockin_margin", "dwell_s", "max_load_factor_g"]
ROLL, PITCH = 0.3163414, 2.705263  # the reference vehicle's I_x, I


@settings(max_examples=60, deadline=None)
@given(st.floats(1e-4, 0.7), st.floats(-np.pi, np.pi), st.floats(0.05, 2.0))
def test_a_tilt_is_the_angle_of_the_tensors_principal_axis(theta, phase, roll):
    """Eq. I1 with I_y = I_z: the principal axis nearest X makes the angle theta with it, turned
    toward (cos phase, sin phase) in (Y, Z); products of the sign of the tilt's components."""
    ty, tz = theta * np.cos(phase), theta * np.sin(phase)
    pxy, pxz = tilt_products(ty, tz, roll, 2.5, 2.5)
    assert tilt_angle(roll, 2.5, 2.5, pxy, pxz)[0] == pytest.approx(theta, rel=1e-9, abs=1e-12)
    axis = np.linalg.eigh(inertia_tensor(roll, 2.5, 2.5, pxy, pxz)[0])[1][:, 0]  # the least inertia: roll < 2.5
    axis *= np.sign(axis[0])
    assert axis[1:] / np.hypot(*axis[1:]) == pytest.approx([np.cos(phase), np.sin(phase)], abs=1e-7)
    assert np.sign(pxy) == np.sign(ty) and np.sign(pxz) == np.sign(tz)


@settings(max_examples=40, deadline=None)
@given(st.floats(1.0, 3.0), st.floats(1.0, 3.0), st.floats(-0.05, 0.05), st.floats(-0.05, 0.05), st.floats(-np.pi, np.pi))
def test_the_offset_frame_tensor_is_the_body_tensor_turned(pitch, yaw, pxy, pxz, angle):
    """Eq. I2: the transverse tensor and the products in the turned frame are R J R^T, and the
    mean transverse inertia does not turn."""
    mean, half, pyz, pxy2, pxz2 = offset_frame_inertia(pitch, yaw, pxy, pxz, angle)
    c, s = np.cos(angle), np.sin(angle)
    turn = np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])
    turned = turn @ inertia_tensor(0.3, pitch, yaw, pxy, pxz)[0] @ turn.T
    assert [turned[0, 1], turned[0, 2], turned[1, 2]] == pytest.approx([-pxy2, -pxz2, -pyz], abs=1e-12)
    assert (turned[1, 1] - turned[2, 2]) / 2 == pytest.approx(half, abs=1e-12)
    assert mean == pytest.approx((turned[1, 1] + turned[2, 2]) / 2, abs=1e-12)


@pytest.mark.parametrize("p", [5.0, 10.0, 20.0])
def test_the_inertial_moment_of_a_tilted_spinning_body_scales_with_p_squared(reference, p):
    """The 6-DOF's rigid-body equations at zero incidence and q = r = 0: the transverse
    accelerations of a tilted body are the body-fixed moment (-I_xz, +I_xy) p^2 / I that the
    linear model takes (Eq. L9), to first order in the products."""
    pxy, pxz = 0.004 * PITCH, -0.003 * PITCH
    batch = make_batch(reference, {"mass.product_xy_slug_ft2": [pxy], "mass.product_xz_slug_ft2": [pxz]})
    state0, vehicles, aero, table = sixdof.inputs(batch)
    state0[:, 10:] = p, 0.0, 0.0
    state0[:, 3:6] = 0.0, 0.0, 1e-9  # no air speed: no aerodynamic moment
    rates = six.derivative(state0, vehicles, aero, table, earth_of(batch))[0][0, 10:]
    # (q_dot, r_dot) = J_T^-1 [p^2 (-I_xz, I_xy) + p_dot (I_xy, I_xz)], p_dot second order
    assert rates[1:] == pytest.approx(np.array([-pxz, pxy]) * p * p / PITCH, rel=2e-4)


def test_the_tilted_trim_is_the_papers_without_tilt_and_the_principal_axis_at_high_spin():
    """Eq. I6: without tilt or inertia difference, rolling_trim_beta and _alpha to the bit; far
    above p_cr the body spins about its principal axis (delta_T -> the tilt, no roll torque)."""
    a0, b0, lam, mu = 0.01, -0.004, np.linspace(0.1, 3.0, 40), 0.05
    beta, alpha = trim.rolling_trim_tilted(a0, b0, lam, mu, 0.0, 0.0, 0.0, 0.0)
    assert np.array_equal(alpha, trim.rolling_trim_alpha(a0, b0, lam, mu))
    assert np.array_equal(beta, trim.rolling_trim_beta(a0, b0, lam, mu))
    beta, alpha = trim.rolling_trim_tilted(0.0, 0.0, 1e4, 0.0, 0.002, -0.001, 0.0, 0.0)
    assert (beta, alpha) == pytest.approx((0.002, -0.001), rel=1e-6)
    assert trim.inertial_roll_acceleration(1e4, alpha, beta, 0.002, -0.001, 0.0, 0.0) == pytest.approx(0.0, abs=1e-6)


def test_unequal_inertias_split_the_resonance_between_pitch_and_yaw():
    """Eq. I6 undamped, with I_y != I_z and no products: alpha_T resonates where p^2 (I_z - I_x)
    = -C_m_alpha q S d, beta_T where p^2 (I_y - I_x) does; lambda is on the mean inertia."""
    iy, iz = 2.8, 2.6
    mean, lateral = 0.5 * (iy + iz), 0.5 * (iy + iz) - ROLL
    q_im = 0.5 * (iy - iz) / lateral
    for inertia, which in ((iz, 1), (iy, 0)):
        lam = np.sqrt(lateral / (inertia - ROLL))  # p at that axis's resonance, over p_cr
        near = trim.rolling_trim_tilted(0.01, 0.01, lam * (1 - 1e-7), 0.0, 0.0, 0.0, 0.0, q_im)
        assert abs(near[which]) > 1e4 * 0.01 and abs(near[1 - which]) < 1.0
    assert mean - ROLL == pytest.approx(lateral)


def outcomes(model, config, columns):
    return model.outcomes(make_batch(config, {k: np.asarray(v, dtype=float) for k, v in columns.items()}))


@pytest.mark.parametrize("model", [linear, analytical])
def test_zero_tilt_is_the_untilted_program_to_the_bit(reference, model):
    """Vehicles without tilt or inertia difference give the same figures to the bit whether their
    block takes the inertial terms (a tilted neighbour) or not: the terms vanish exactly."""
    config = load(VehicleConfig, REFERENCE)
    cn0 = np.linspace(1e-4, 5e-4, 9)
    plain = outcomes(model.MODEL, config, {"asymmetry.cn0": cn0})
    mixed = outcomes(model.MODEL, config, {"asymmetry.cn0": np.append(cn0, 3e-4),
                                           "mass.product_xz_slug_ft2": np.append(np.zeros(9), 0.01)})  # fmt: skip
    assert mixed[OUTCOME_COLUMNS].iloc[:9].equals(plain[OUTCOME_COLUMNS])
    assert not mixed[OUTCOME_COLUMNS].iloc[9].equals(outcomes(model.MODEL, config, {"asymmetry.cn0": [3e-4]})[OUTCOME_COLUMNS].iloc[0])


@pytest.mark.parametrize("model", [linear, analytical])
def test_a_mirror_image_vehicle_rolls_the_other_way(model):
    """Reflected in its X-Z plane (Y -> -Y): offset, C_n0, I_xy, p_i and r_i change sign, and so
    does p, at every step; |p| / p_cr and the class stay."""
    config = load(VehicleConfig, REFERENCE, ["mass.yaw_inertia_slug_ft2=2.76"])
    columns = {"asymmetry.cn0": [2.8e-4], "asymmetry.cm0": [1e-4], "mass.product_xy_slug_ft2": [0.008],
               "mass.product_xz_slug_ft2": [-0.005], "entry.roll_rate_rad_s": [12.56], "entry.yaw_rate_rad_s": [0.07]}
    mirror = {**columns, **{k: [-columns[k][0]] for k in ("asymmetry.cn0", "mass.product_xy_slug_ft2",
                                                         "entry.roll_rate_rad_s", "entry.yaw_rate_rad_s")}}  # fmt: skip
    a = outcomes(model.MODEL, config, {**columns, "asymmetry.cg_offset_y_ft": [0.0025]}).iloc[0]
    b = outcomes(model.MODEL, config, {**mirror, "asymmetry.cg_offset_y_ft": [-0.0025]}).iloc[0]
    assert b["p_max_q_rad_s"] == pytest.approx(-a["p_max_q_rad_s"], rel=1e-9)
    assert b["lockin_margin"] == pytest.approx(a["lockin_margin"], rel=1e-9) and a["roll_class"] == b["roll_class"]


@pytest.mark.parametrize("model", [linear, analytical])
def test_products_turn_with_the_body_axes(model):
    """Body axes turned by -90 degrees about X (y' = -z, z' = y): the offset along Z, the trim
    moments, products (I_xy, I_xz as the vector (y, z)), entry incidence and rates turned with
    it; the same roll history."""
    config = load(VehicleConfig, REFERENCE)
    a = outcomes(model.MODEL, config, {"mass.product_xy_slug_ft2": [0.006], "mass.product_xz_slug_ft2": [-0.004]}).iloc[0]
    b = outcomes(model.MODEL, config, {"asymmetry.cg_offset_y_ft": [0.0], "asymmetry.cg_offset_z_ft": [0.0025],
                                       "asymmetry.cn0": [0.0], "asymmetry.cm0": [-config.asymmetry.cn0],
                                       "mass.product_xy_slug_ft2": [0.004], "mass.product_xz_slug_ft2": [0.006],
                                       "entry.alpha_deg": [0.0], "entry.beta_deg": [-config.entry.alpha_deg],
                                       "entry.pitch_rate_rad_s": [-config.entry.yaw_rate_rad_s], "entry.yaw_rate_rad_s": [0.0]}).iloc[0]  # fmt: skip
    assert b["p_max_q_rad_s"] == pytest.approx(a["p_max_q_rad_s"], rel=1e-9)


@settings(max_examples=15, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(-0.01, 0.01), st.floats(-0.01, 0.01), st.floats(-6e-4, 6e-4),
       st.floats(-6e-4, 6e-4))  # fmt: skip
def test_the_vehicle_turned_by_half_a_turn_rolls_alike(angle, pxy, pxz, cm0, cn0):
    """The c.g. offset at any phase, the tilt, the trim moments and the entry incidence and rates
    all turned by pi about X (each transverse vector negated) are the same vehicle: the same p
    at max q and class, in either screen (with Eq. L12's large-trim kinematics in the linear one)."""
    config = load(VehicleConfig, REFERENCE, ["mass.yaw_inertia_slug_ft2=2.76"])
    e = config.entry
    columns = {"asymmetry.cg_offset_y_ft": 0.0025 * np.cos(angle), "asymmetry.cg_offset_z_ft": 0.0025 * np.sin(angle),
               "mass.product_xy_slug_ft2": pxy, "mass.product_xz_slug_ft2": pxz, "asymmetry.cm0": cm0, "asymmetry.cn0": cn0,
               "entry.alpha_deg": e.alpha_deg, "entry.beta_deg": 0.1, "entry.pitch_rate_rad_s": 0.02,
               "entry.yaw_rate_rad_s": e.yaw_rate_rad_s}  # fmt: skip
    turned = {k: -v for k, v in columns.items()}
    for model in (linear, analytical):
        a, b = (outcomes(model.MODEL, config, {k: [v] for k, v in c.items()}).iloc[0] for c in (columns, turned))
        assert b["p_max_q_rad_s"] == pytest.approx(a["p_max_q_rad_s"], rel=1e-8)
        assert a["roll_class"] == b["roll_class"]


@pytest.mark.parametrize("changes, plane, within", [
    (["mass.product_xz_slug_ft2=0.013526"], "in", 0.03),  # +0.5 % of I
    (["mass.product_xy_slug_ft2=-0.013526"], "in", 0.03),  # -0.5 % of I
    (["mass.product_xz_slug_ft2=-0.013526"], "in", 0.03),
    (["mass.product_xy_slug_ft2=0.013526"], "in", 0.03),
    (["mass.product_xz_slug_ft2=0.013526"], "out", 0.05),  # the trims of 0.2 rad: Eq. L12's
    (["mass.product_xy_slug_ft2=0.013526"], "out", 0.05),
    (["mass.product_xz_slug_ft2=-0.013526"], "out", 0.05),
    (["mass.product_xy_slug_ft2=-0.013526"], "out", 0.05),
    (["mass.product_xz_slug_ft2=0.0027053"], "out", 0.05),  # +0.1 % of I
    (["mass.product_xy_slug_ft2=-0.0027053"], "in", 0.03),  # -0.1 % of I
    (["mass.yaw_inertia_slug_ft2=2.7594"], "in", 0.05),  # I + 2 %
    (["mass.yaw_inertia_slug_ft2=2.6512"], "out", 0.05),  # I - 2 %
])  # fmt: skip
def test_the_linear_models_critical_value_is_the_sixdofs(changes, plane, within):
    """The critical value of the linear model within 3 % of the 6-DOF's in plane and 5 % out of
    plane for a tilt of 0.1-0.5 % of I, and within 5 % for a yaw inertia 2 % from the pitch one
    (the issue's bars); searched to 1 % here (the figures to 1e-4: scripts/tilt_agreement.py,
    docs/linear-model.md: the largest ratio 1.022, out of plane at I_xy = +0.5 %)."""
    config = load(VehicleConfig, REFERENCE, changes)
    found = {}
    for name, model in (("linear", linear.MODEL), ("sixdof", sixdof.MODEL)):
        found[name] = critical_asymmetry(config, plane, model.outcomes, rel_tol=1e-2).bracket
    # brackets [lo, hi] of 1 %: their ratio within the tolerance at either end
    assert found["linear"][1] / found["sixdof"][0] < 1 + within and found["linear"][0] / found["sixdof"][1] > 1 - within


def test_a_tilt_beyond_the_small_angle_range_is_for_the_sixdof_only(reference):
    """The linear model and the analytical program refuse a tilt beyond MAX_SMALL_TILT_RAD,
    naming the fields and the limit; the 6-DOF takes it."""
    batch = make_batch(reference, {"asymmetry.principal_axis_tilt_z_rad": [0.0, 1.5 * MAX_SMALL_TILT_RAD]})
    with pytest.raises(SpecError, match=f"asymmetry.principal_axis_tilt_y_rad.*beyond the {MAX_SMALL_TILT_RAD} rad.*sixdof"):
        roll_vehicles(batch)
    assert np.all(np.isfinite(sixdof.inputs(batch)[1].inertia))
    roll_vehicles(make_batch(reference, {"asymmetry.principal_axis_tilt_z_rad": [0.9 * MAX_SMALL_TILT_RAD]}))


@pytest.mark.parametrize("columns, fault", [
    ({"mass.product_xz_slug_ft2": [2.0]}, "not positive definite"),
    ({"mass.yaw_inertia_slug_ft2": [3.2]}, "triangle inequality"),
    ({"asymmetry.principal_axis_tilt_y_rad": [0.8]}, "pi/4"),
])  # fmt: skip
def test_an_unphysical_tensor_is_refused_naming_its_fields(columns, fault):
    config = load(VehicleConfig, REFERENCE, ["mass.yaw_inertia_slug_ft2=2.705263"])
    with pytest.raises(SpecError, match=fault) as error:
        make_batch(config, columns)
    assert next(iter(columns)) in str(error.value) or "principal_axis_tilt" in str(error.value)
