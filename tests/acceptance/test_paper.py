"""The paper's own numbers (docs/reference-vehicle.md), held to the issue's bars."""

import numpy as np
import pytest

from tolerance.models import analytical
from tolerance.models.batch import make_batch
from tolerance.reproduction import criticals, with_step

from .paper import CM0_CRITICAL, CN0_CRITICAL, DELTA_P_MAX_Q_RAD_S, OUT_OVER_IN, P_CR_MAX_Q_RAD_S, T_MAX_Q_S


@pytest.fixture(scope="module")
def found(reference):
    return criticals(reference)


def test_max_q_and_critical_rate(reference):
    table = analytical.outcomes(make_batch(reference))
    assert table["t_max_q_s"].iloc[0] == pytest.approx(T_MAX_Q_S, abs=0.5)
    assert table["p_cr_max_q_rad_s"].iloc[0] == pytest.approx(P_CR_MAX_Q_RAD_S, rel=0.03)


def test_lockin_roll_rate_change_by_max_q(reference, found):
    inside, _ = found
    just_locked = analytical.outcomes(make_batch(reference, {"asymmetry.cn0": [inside.simulated * 1.001]}))
    assert just_locked["roll_class"].iloc[0] == "persistent_lockin"
    assert just_locked["delta_p_max_q_rad_s"].iloc[0] == pytest.approx(DELTA_P_MAX_Q_RAD_S, rel=0.08)


def test_critical_asymmetries(found):
    inside, outside = found
    assert inside.coefficient == "cn0" and outside.coefficient == "cm0"
    assert inside.simulated == pytest.approx(CN0_CRITICAL, rel=0.10)
    assert outside.simulated == pytest.approx(CM0_CRITICAL, rel=0.10)
    assert abs(outside.simulated) / inside.simulated == pytest.approx(OUT_OVER_IN, rel=0.10)


def test_in_plane_criterion_eq31(found):
    inside, outside = found
    assert inside.criterion == pytest.approx(inside.simulated, rel=0.15)
    assert np.sign(outside.criterion) == np.sign(outside.simulated)


def test_critical_values_converged_in_step(reference, found):
    halved = criticals(with_step(reference, reference.numerics.roll_step_s / 2))
    for coarse, fine in zip(found, halved):
        assert abs(fine.simulated / coarse.simulated - 1) < 0.005


def test_offset_along_z_gives_the_same_critical_magnitudes(reference, found):
    turned = reference.model_copy(update={"asymmetry": reference.asymmetry.model_copy(
        update={"cg_offset_y_ft": 0.0, "cg_offset_z_ft": 0.0025})})  # fmt: skip
    inside, outside = criticals(turned)
    assert inside.simulated == pytest.approx(found[0].simulated, rel=1e-3)
    assert outside.simulated == pytest.approx(found[1].simulated, rel=1e-3)


def test_mach_dependent_criterion_uses_the_coefficients_at_max_q():
    """The illustrative Mach-table vehicle: Eq. 31 is evaluated with the table at the Mach
    number of max q, and lands within 15 % of the program's critical C_n0 (the paper's rule)."""
    from tolerance.critical import criterion_at_max_q
    from tolerance.physics.aero import table_lookup
    from tolerance.specs import VehicleConfig, load

    from ..conftest import CONFIGS

    config = load(VehicleConfig, CONFIGS / "reference-1969-mach.yaml", ["asymmetry.cn0=0"])
    crit = criterion_at_max_q(config)
    history, _ = analytical.simulate(make_batch(config))
    mach = history["mach"].iloc[int(round(crit["t_max_q_s"] / config.numerics.roll_step_s))]
    nodes = np.array([row.mach for row in config.aero.table])
    cma = np.array([[row.cma_per_rad for row in config.aero.table]])
    assert crit["cma_max_q"] == pytest.approx(table_lookup(nodes, cma, np.array([mach]))[0], rel=1e-3)
    assert crit["cma_max_q"] != config.aero.table[-1].cma_per_rad
    inside, _ = criticals(config)
    assert inside.criterion == pytest.approx(inside.simulated, rel=0.15)
