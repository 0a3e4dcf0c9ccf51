"""The JSBSim model: the aircraft JSBSim builds from our vehicle (mass, inertia tensor, c.g.),
the entry state it starts from, its forces and accelerations there against the 6-DOF's
equations, the residual differences docs/jsbsim.md states, step convergence, and its runs beside
the 6-DOF's. Without JSBSim installed only the error a user then sees is checked."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tolerance.cli import main
from tolerance.models import RollModel, get_model, sixdof
from tolerance.models.batch import earth_of, make_batch
from tolerance.physics import sixdof as six
from tolerance.physics.atmosphere import standard_density_slug_ft3
from tolerance.physics.inertia import inertia_tensor
from tolerance.specs.loading import SpecError, load
from tolerance.specs.vehicle import VehicleConfig

from ..conftest import CONFIGS

MACH_CONFIG = CONFIGS / "reference-1969-mach.yaml"
# The 6-DOF step of the comparison with JSBSim (docs/jsbsim.md): a max-q step rounded alike
# (its default, 8 ms, rounds max q to its own step: 0.04 % in p at max q, docs/batched-kernels.md).
JSBSIM_SIXDOF_STEP_S = 0.002


def test_without_jsbsim_the_model_names_the_install(monkeypatch, capsys):
    """get_model and the CLI: exit 2, one paragraph naming `pip install 'tolerance[jsbsim]'`."""
    monkeypatch.setitem(sys.modules, "jsbsim", None)  # `import jsbsim` now raises ImportError
    for name in [m for m in sys.modules if m.startswith("tolerance.models.jsbsim")]:
        monkeypatch.delitem(sys.modules, name)
    with pytest.raises(SpecError, match=r"pip install 'tolerance\[jsbsim\]'"):
        get_model("jsbsim")
    assert main(["simulate", str(CONFIGS / "reference-1969.yaml"), "--model", "jsbsim"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "Traceback" not in err and "tolerance[jsbsim]" in err and err.strip().count("\n") == 0


jsbsim = pytest.importorskip("jsbsim", reason="JSBSim is not installed: pip install 'tolerance[jsbsim]' (.ci/run installs it)")

from tolerance.models.jsbsim import aircraft, flight  # noqa: E402
from tolerance.models.jsbsim import model as jsb  # noqa: E402


def mach_batch(values: dict, earth: str = "flat", atmosphere: str = "exponential"):
    """The Mach-table vehicle at 80,000 ft (Mach 2 to 19 for 2,000 to 19,000 ft/s), yaw inertia
    apart from pitch, one vehicle with `values` for its dotted fields."""
    config = load(VehicleConfig, MACH_CONFIG, [f"earth={{model: {earth}}}", f"atmosphere={{model: {atmosphere}}}",
                                               "entry.altitude_ft=80000", "mass.yaw_inertia_slug_ft2=2.9"])  # fmt: skip
    return make_batch(config, {k: np.array([v]) for k, v in values.items()})


def started(batch):
    """JSBSim at the entry state of vehicle 0 of the batch, and that state (13,)."""
    state0 = sixdof.inputs(batch)[0][0]
    return flight.start(aircraft.aircraft_xml(batch, 0), flight.initial_conditions(state0)), state0


def sixdof_rates(batch, state):
    """The 6-DOF's (p_dot, q_dot, r_dot) rad/s^2 and aerodynamic force in body axes (lb) at `state`."""
    _, vehicles, aero, table = sixdof.inputs(batch)
    earth = earth_of(batch)
    ds = six.derivative(state[None], vehicles, aero, table, earth)[0][0]
    if earth.radius_ft is None:
        gravity = np.array([0.0, 0.0, earth.gravity_ft_s2])
    else:
        centre = state[six.POSITION] - np.array([0.0, 0.0, earth.radius_ft])
        gravity = -earth.gravity_ft_s2 * earth.radius_ft**2 * centre / np.linalg.norm(centre) ** 3
    return ds[six.RATES], batch["mass.mass_slug"][0] * flight.body_to_local(state).T @ (ds[six.VELOCITY] - gravity)


SPEED_OF_SOUND = 2e-6  # JSBSim's speed of sound against the 6-DOF's, relative (docs/jsbsim.md)
vehicles = st.fixed_dictionaries(
    {
        "asymmetry.cg_offset_y_ft": st.floats(-0.02, 0.02),
        "asymmetry.cg_offset_z_ft": st.floats(-0.02, 0.02),
        "asymmetry.cm0": st.floats(-2e-3, 2e-3),
        "asymmetry.cn0": st.floats(-2e-3, 2e-3),
        "mass.product_xy_slug_ft2": st.floats(-0.05, 0.05),
        "mass.product_xz_slug_ft2": st.floats(-0.05, 0.05),
        "entry.alpha_deg": st.floats(-8, 8),
        "entry.beta_deg": st.floats(-8, 8),
        "entry.roll_rate_rad_s": st.floats(-40, 40),
        "entry.pitch_rate_rad_s": st.floats(-2, 2),
        "entry.yaw_rate_rad_s": st.floats(-2, 2),
        "entry.velocity_ft_s": st.floats(2000, 19000),
        "aero.table.1.clp_per_rad": st.floats(-0.05, 0.0),
        "aero.table.1.cl0": st.floats(-1e-4, 1e-4),
        "aero.table.2.cl0": st.floats(-1e-4, 1e-4),
    }
)


@settings(max_examples=30, deadline=None)
@given(values=vehicles, earth=st.sampled_from(["flat", "spherical"]), atmosphere=st.sampled_from(["exponential", "us1976"]))
def test_forces_and_accelerations_at_entry_are_the_sixdofs(values, earth, atmosphere):
    """JSBSim's aerodynamic force (body axes) and angular accelerations at the entry state are the
    6-DOF's equations there: frames, inertia tensor, c.g. transfer, incidences, Mach tables. What
    is left is JSBSim's speed of sound (2e-6) and, in the 1976 atmosphere, its density (4e-6 at
    80,000 ft; docs/jsbsim.md)."""
    batch = mach_batch(values, earth, atmosphere)
    fdm, state = started(batch)
    rates, force = sixdof_rates(batch, state)
    close = 5e-6 if atmosphere == "exponential" else 2e-5
    jsb_force = np.array([fdm[f"forces/fb{a}-aero-lbs"] for a in "xyz"])
    jsb_rates = np.array([fdm[f"accelerations/{a}dot-rad_sec2"] for a in "pqr"])
    # Absolute floors at round-off (lb, rad/s^2) for a vehicle with no incidence and no trim.
    np.testing.assert_allclose(jsb_force, force, rtol=0, atol=close * np.max(np.abs(force)) + 1e-9)
    # A rate from one Mach-dependent coefficient alone (C_l0 between rows of opposite sign) moves
    # with Mach far more than the largest rate does: its share of JSBSim's speed of sound is the
    # 6-DOF's own change when the speed moves by that much (and q with it, by twice as much).
    shifted = state.copy()
    shifted[3:6] *= 1 + SPEED_OF_SOUND
    mach_share = np.abs(sixdof_rates(batch, shifted)[0] - rates)
    np.testing.assert_array_less(np.abs(jsb_rates - rates), close * np.max(np.abs(rates)) + mach_share + 1e-12)


@pytest.mark.filterwarnings("ignore:the matrix subclass:PendingDeprecationWarning")  # JSBSim's numpy matrices
@settings(max_examples=20, deadline=None)
@given(values=vehicles)
def test_jsbsim_builds_our_mass_properties_and_entry(values):
    """Mass, the inertia tensor about the c.g. (products' signs through the structural frame),
    the c.g. displaced from the reference point, and the entry: position, attitude, body velocity
    and rates as the 6-DOF's initial state."""
    batch = mach_batch(values)
    fdm, state = started(batch)
    inertia = inertia_tensor(batch["mass.roll_inertia_slug_ft2"], batch["mass.pitch_inertia_slug_ft2"], 2.9,
                             batch["mass.product_xy_slug_ft2"], batch["mass.product_xz_slug_ft2"])[0]  # fmt: skip
    np.testing.assert_allclose(fdm.get_mass_balance().get_J(), inertia, rtol=0, atol=1e-12)
    assert fdm["inertia/mass-slugs"] == pytest.approx(batch["mass.mass_slug"][0], rel=1e-12)
    dy, dz = batch["asymmetry.cg_offset_y_ft"][0], batch["asymmetry.cg_offset_z_ft"][0]
    np.testing.assert_allclose(np.asarray(fdm.get_mass_balance().get_xyz_cg()).ravel(), [0.0, 12 * dy, -12 * dz], atol=1e-12)
    local_to_body = flight.body_to_local(state).T
    np.testing.assert_allclose(fdm.get_propagate().get_Tl2b(), local_to_body, atol=1e-12)
    np.testing.assert_allclose(np.asarray(fdm.get_propagate().get_uvw()).ravel(), local_to_body @ state[3:6], rtol=1e-12, atol=1e-9)
    assert fdm["position/h-sl-ft"] == pytest.approx(80000.0, abs=1e-6)
    np.testing.assert_allclose([fdm[f"velocities/{a}-rad_sec"] for a in "pqr"], state[10:13], atol=1e-12)


def test_jsbsim_us1976_density_within_the_stated_residual():
    """JSBSim's 1976 atmosphere and ours (docs/jsbsim.md): density within 1e-5 to 100,000 ft and
    1e-4 to 250,000 ft (its constants R*, M0 differ in the sixth digit). Above 86 km (282,000 ft)
    JSBSim keeps the 86-km temperature while ours follows the standard's layers there
    (docs/reliability.md): at 400,000 ft JSBSim's density is 0.68 of the standard's."""
    fdm, _ = started(mach_batch({}, "spherical", "us1976"))
    for h in (0.0, 36000.0, 80000.0, 100000.0, 250000.0):
        fdm["ic/h-sl-ft"] = h
        fdm.run_ic()
        off = fdm["atmosphere/rho-slugs_ft3"] / standard_density_slug_ft3(np.array(h)) - 1.0
        assert abs(off) < (1e-5 if h <= 100000.0 else 1e-4), (h, off)


def test_flat_earth_as_a_large_sphere_residual(reference):
    """The flat earth is a sphere of FLAT_EARTH_RADIUS_FT: in our own 6-DOF that sphere moves p at
    max q and the peak load factor by under 1e-5 of the flat earth's (docs/jsbsim.md)."""
    model = get_model("sixdof")
    flat = load(VehicleConfig, CONFIGS / "reference-1969.yaml", ["asymmetry.cn0=0.0006", f"numerics.sixdof_step_s={JSBSIM_SIXDOF_STEP_S}"])
    sphere = flat.model_copy(update={"earth": load(VehicleConfig, CONFIGS / "reference-1969.yaml", [
        "earth={model: spherical, radius_ft: %r}" % aircraft.FLAT_EARTH_RADIUS_FT]).earth})  # fmt: skip
    a, b = model.simulate(make_batch(flat))[1], model.simulate(make_batch(sphere))[1]
    assert b.p_max_q_rad_s == pytest.approx(a.p_max_q_rad_s, rel=1e-5)
    assert b.max_load_factor_g == pytest.approx(a.max_load_factor_g, rel=1e-5)


def test_runs_beside_the_sixdof_and_step_convergence(monkeypatch):
    """Two vehicles through the parallel path (2 processes) and one at half the step: p at max q
    within 1e-5 of the 6-DOF's at 2 ms (measured 1.3e-6) and of itself at 0.5 ms (measured 5e-8), the
    same classes, the history beside the 6-DOF's."""
    monkeypatch.setenv(jsb.JOBS_VARIABLE, "2")
    config = load(VehicleConfig, CONFIGS / "reference-1969.yaml", [f"numerics.sixdof_step_s={JSBSIM_SIXDOF_STEP_S}"])
    batch = make_batch(config, {"asymmetry.cn0": np.array([0.0001, 0.0006])})
    ours, theirs = get_model("jsbsim").outcomes(batch), get_model("sixdof").outcomes(batch)
    assert list(ours["roll_class"]) == list(theirs["roll_class"]) == ["transient", "supercritical"]
    np.testing.assert_allclose(ours["p_max_q_rad_s"], theirs["p_max_q_rad_s"], rtol=1e-5)
    np.testing.assert_allclose(ours["max_load_factor_g"], theirs["max_load_factor_g"], rtol=1e-5)
    np.testing.assert_array_equal(ours["t_max_q_s"], theirs["t_max_q_s"])
    history, outcome = jsb.simulate(batch, 1)
    six_history, _ = get_model("sixdof").simulate(batch, 1)
    assert list(history.columns) == list(six_history.columns)
    n = min(len(history), len(six_history))
    assert abs(len(history) - len(six_history)) <= 1
    np.testing.assert_allclose(history["p_rad_s"][:n], six_history["p_rad_s"][:n], rtol=1e-5)
    np.testing.assert_allclose(history["alpha_t_rad"][:n], six_history["alpha_t_rad"][:n], rtol=1e-3, atol=1e-6)
    assert outcome["p_max_q_rad_s"] == ours["p_max_q_rad_s"][1]
    monkeypatch.setattr(flight, "STEP_S", 0.0005)
    monkeypatch.setattr(jsb, "STEP_S", 0.0005)
    half = jsb.outcomes(batch.take(np.array([1])))
    assert half["p_max_q_rad_s"][0] == pytest.approx(ours["p_max_q_rad_s"][1], rel=1e-6)


def test_a_roll_torque_spins_jsbsim_up_as_it_does_the_sixdof():
    """C_l0 = 2e-6 and no other asymmetry: p at max q within 1e-5 of the 6-DOF's, as for the
    other coefficients (runs beside the 6-DOF above), some 43 % above p_i."""
    config = load(VehicleConfig, CONFIGS / "reference-1969.yaml", ["asymmetry.cg_offset_y_ft=0", "asymmetry.cn0=0"])
    batch = make_batch(config, {"aero.table.0.cl0": np.array([2e-6])})
    ours, theirs = get_model("jsbsim").outcomes(batch), get_model("sixdof").outcomes(batch)
    np.testing.assert_allclose(ours["p_max_q_rad_s"], theirs["p_max_q_rad_s"], rtol=1e-5)
    assert ours["p_max_q_rad_s"][0] > 1.4 * config.entry.roll_rate_rad_s


def test_a_run_that_goes_nan_stops_with_exit_2(monkeypatch):
    """A NaN in a JSBSim history names the vehicle (or its sample id) and the time instead of being classified."""
    assert isinstance(get_model("jsbsim"), RollModel)
    real = flight.fly

    def spoilt(*args, **kwargs):
        steps, history = real(*args, **kwargs)
        steps["p_rad_s"][1500:] = np.nan
        return steps, history

    monkeypatch.setenv(jsb.JOBS_VARIABLE, "1")
    monkeypatch.setattr(jsb, "fly", spoilt)
    batch = make_batch(load(VehicleConfig, CONFIGS / "reference-1969.yaml"), n=2)
    with pytest.raises(SpecError, match="vehicle 0 became NaN or infinite at t = 1.5 s"):
        jsb.outcomes(batch)
    with pytest.raises(SpecError, match="sample 17 became NaN"):  # a campaign's truth runs, named by their ids
        jsb.outcomes(batch, ids=np.array([17, 4]))
