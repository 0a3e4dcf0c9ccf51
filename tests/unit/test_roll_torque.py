"""The roll-torque coefficient C_l0 (a column of the aero table): the spin-up it drives is the
integral of its roll acceleration, the analytical program, the linear model and the 6-DOF agree
on it, its mirror image spins the other way, its scale multiplies the column, and the fused
kernels give the stored paths' figures with it. (Its default 0 changes no outcome to the bit:
scripts/outcome_digest.py against the checkout before it, every model and path.)"""

import numpy as np
import pandas as pd
import pytest
from scipy.integrate import cumulative_simpson

from tolerance.models import analytical, get_model, linear, sixdof
from tolerance.models.batch import make_batch
from tolerance.models.outcome import outcome_table
from tolerance.physics import linear as linear_kernel
from tolerance.physics import trim
from tolerance.specs import VehicleConfig, load

from ..conftest import CONFIGS

SYMMETRIC = ["asymmetry.cg_offset_y_ft=0", "asymmetry.cg_offset_z_ft=0", "asymmetry.cm0=0", "asymmetry.cn0=0"]
# C_l0 of the Mach-table vehicle's rows (Mach 2, 5, 12, 20): a fin cant's, C_N_alpha of a fin
# falling as 1 / sqrt(M^2 - 1) (configs/full-tolerances.yaml's column at its 3-sigma limit)
MACH_CL0 = (2.22e-5, 7.84e-6, 3.21e-6, 1.92e-6)


def symmetric(name: str) -> VehicleConfig:
    """A vehicle with no other asymmetry: no c.g. offset, no trim moments."""
    return load(VehicleConfig, CONFIGS / name, SYMMETRIC)


def torques(config: VehicleConfig, cl0: np.ndarray) -> dict[str, np.ndarray]:
    """Columns for vehicles whose C_l0 column is `cl0` (n,) times the Mach column MACH_CL0
    normalised to its first row, or (one-row table) `cl0` itself."""
    shape = np.array(MACH_CL0) / MACH_CL0[0] if len(config.aero.table) > 1 else np.ones(1)
    return {f"aero.table.{i}.cl0": cl0 * shape[i] for i in range(len(config.aero.table))}


@pytest.mark.parametrize("name", ["reference-1969.yaml", "reference-1969-mach.yaml"])
def test_the_three_models_agree_on_the_spin_up_of_a_roll_torque(name):
    """C_l0 = 2e-6 (the constant table; the Mach table's first row 2.22e-5 falling with Mach),
    no other asymmetry: p at max q of the linear model within 1e-3 of the 6-DOF's (measured 3e-5
    and 5e-4) and the analytical program's within 1e-2 (issue 22 asks 3 %): it takes max q on its
    0.2-s roll step (35.0 s against 34.96 s), where p still gains 2 rad/s^2 on the Mach table
    (measured 4e-3; 3e-5 on the constant one); and above the value without the torque by more
    than 10 % (43 % and 54 %)."""
    config = symmetric(name)
    cl0 = np.array([0.0, 2e-6 if name == "reference-1969.yaml" else MACH_CL0[0]])
    batch = make_batch(config, torques(config, cl0))
    p = {m: get_model(m).outcomes(batch)["p_max_q_rad_s"].to_numpy() for m in ("analytical", "linear", "sixdof")}
    for model, close in (("analytical", 1e-2), ("linear", 1e-3)):
        assert p[model][1] == pytest.approx(p["sixdof"][1], rel=close), model
        assert p[model][0] == pytest.approx(config.entry.roll_rate_rad_s, rel=1e-6)  # no torque, no asymmetry: p stays
    assert p["sixdof"][1] > 1.1 * p["sixdof"][0]


@pytest.mark.parametrize("model", [analytical, linear])
def test_the_spin_up_is_the_integral_of_the_roll_acceleration(model):
    """No asymmetry, no roll damping: p(t) - p_i = (S d / I_x) int C_l0(M) q dt (Eq. 21's roll
    torque), the integral by Simpson's rule over the flight conditions the kernels sample (the
    analytical program's RK4 of a function of t alone is that rule: agreement to rounding; the
    linear model interpolates the samples linearly in time, within 1e-4)."""
    config = symmetric("reference-1969-mach.yaml")
    batch = make_batch(config, torques(config, np.array([MACH_CL0[0]])))
    if model is analytical:
        flight, _, result = analytical.run(batch, keep_history=True)
        p, step, close = result.p_history[0], result.step_s, 1e-9
    else:
        flight, out = linear.run(batch, keep_history=True)
        p, step, close = out.history[0, :, linear_kernel.H_P], config.numerics.linear_step_s, 1e-4
    m = config.mass
    t = flight.t_s[: flight.last[0] + 1]
    accel = trim.roll_torque_acceleration(flight.cl0[0, : t.size], flight.q_psf[0, : t.size], m.reference_area_ft2,
                                          m.reference_length_ft, m.roll_inertia_slug_ft2)  # fmt: skip
    gained = cumulative_simpson(accel, x=t, initial=0.0)
    steps = np.arange(p.size) * step
    inside = steps <= t[-1]
    expected = config.entry.roll_rate_rad_s + np.interp(steps[inside], t, gained)
    total = gained[-1]
    assert total > 10.0  # it does spin up
    np.testing.assert_allclose(p[inside], expected, rtol=0, atol=close * total if model is linear else 1e-9 * total + 1e-12)


@pytest.mark.parametrize("model", ["analytical", "linear", "sixdof"])
def test_the_mirror_image_of_a_roll_torque_spins_the_other_way(model):
    """The reference vehicle without its c.g. offset (whose direction would turn the 6-DOF's
    entry bank) mirrored in its XZ plane, the trajectory's (gravity stays), C_l0 with it: C_l0,
    p_i, C_n0 and r of opposite sign give p of opposite sign and the same class."""
    config = load(VehicleConfig, CONFIGS / "reference-1969.yaml", ["asymmetry.cg_offset_y_ft=0"])
    mirrored = {"aero.table.0.cl0": 3e-6, "entry.roll_rate_rad_s": 12.56, "asymmetry.cn0": 1e-4, "entry.yaw_rate_rad_s": 0.07}
    batch = make_batch(config, {path: np.array([x, -x]) for path, x in mirrored.items()})
    table = get_model(model).outcomes(batch)
    assert table["p_max_q_rad_s"][0] == pytest.approx(-table["p_max_q_rad_s"][1], rel=1e-9)
    assert table["p_max_q_rad_s"][0] > 14.0 and table["roll_class"][0] == table["roll_class"][1]


def test_the_scale_multiplies_the_column_either_sign():
    """aero.scale.cl0 = -2 on a C_l0 column flies as the column times -2, to the bit, in the
    analytical program and in the 6-DOF's tables."""
    config = symmetric("reference-1969-mach.yaml")
    scaled = make_batch(config, {**torques(config, np.array([1e-6])), "aero.scale.cl0": np.array([-2.0])})
    direct = make_batch(config, torques(config, np.array([-2e-6])))
    pd.testing.assert_frame_equal(analytical.outcomes(scaled), analytical.outcomes(direct))
    assert np.array_equal(sixdof.inputs(scaled)[2].cl0, sixdof.inputs(direct)[2].cl0)


def test_the_fused_kernels_fly_a_roll_torque_as_the_stored_paths_do():
    """Vehicles of their own trajectories and C_l0 columns: fused and stored the same to the bit,
    for the analytical program and the linear model."""
    config = load(VehicleConfig, CONFIGS / "reference-1969-mach.yaml")
    rng = np.random.default_rng(22)
    n = 100
    columns = {"entry.velocity_ft_s": rng.normal(19500, 100, n), "asymmetry.cn0": rng.normal(2.5e-4, 1e-4, n)}
    batch = make_batch(config, {**torques(config, rng.normal(0.0, MACH_CL0[0], n)), **columns})
    assert analytical.outcomes(batch).equals(outcome_table(batch, analytical.run(batch).result))
    pd.testing.assert_frame_equal(outcome_table(batch, linear.run_fused(batch).result),
                                  outcome_table(batch, linear.run(batch).run.result), check_exact=True)  # fmt: skip
