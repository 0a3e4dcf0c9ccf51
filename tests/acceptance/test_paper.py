"""The paper's own numbers (see shared/physics.md), held to the issue's bars."""

import numpy as np
import pytest

from tolerance import analytical
from tolerance.batch import make_batch
from tolerance.reproduction import criticals, with_step


@pytest.fixture(scope="module")
def found(reference):
    return criticals(reference)


def test_max_q_and_critical_rate(reference):
    table = analytical.outcomes(make_batch(reference))
    assert table["t_max_q_s"].iloc[0] == pytest.approx(35.0, abs=0.5)
    assert table["p_cr_max_q_rad_s"].iloc[0] == pytest.approx(41.0, rel=0.03)


def test_lockin_roll_rate_change_by_max_q(reference, found):
    inside, _ = found
    just_locked = analytical.outcomes(make_batch(reference, {"asymmetry.cn0": [inside.simulated * 1.001]}))
    assert just_locked["roll_class"].iloc[0] == "persistent_lockin"
    assert just_locked["delta_p_max_q_rad_s"].iloc[0] == pytest.approx(33.0, rel=0.08)


def test_critical_asymmetries(found):
    inside, outside = found
    assert inside.coefficient == "cn0" and outside.coefficient == "cm0"
    assert inside.simulated == pytest.approx(0.000260, rel=0.10)
    assert outside.simulated == pytest.approx(-0.000520, rel=0.10)
    assert abs(outside.simulated) / inside.simulated == pytest.approx(2.0, rel=0.10)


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
