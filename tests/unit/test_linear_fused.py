"""The linear model's fused kernel (each vehicle's point-mass trajectory integrated alongside its
angular motion) against the stored path (trajectories first, then the table of flight
conditions): the same figures to the bit, whatever the batch, the steps or where max q falls;
which of the two a batch takes; and its step check."""

import numpy as np
import pandas as pd
import pytest

from tolerance.bench import _full_tolerances
from tolerance.models import linear
from tolerance.models.batch import make_batch
from tolerance.models.outcome import outcome_table
from tolerance.specs import VehicleConfig, load
from tolerance.specs.loading import SpecError

from ..conftest import CONFIGS


def with_numerics(config, **numerics):
    return config.model_copy(update={"numerics": config.numerics.model_copy(update=numerics)})


def both(batch):
    """(fused, stored) outcome tables of a batch."""
    return outcome_table(batch, linear.run_fused(batch).result), outcome_table(batch, linear.run(batch).run.result)


@pytest.fixture(scope="module")
def mach_table():
    return load(VehicleConfig, CONFIGS / "reference-1969-mach.yaml", [])


@pytest.mark.parametrize(
    "config_name, numerics",
    [
        ("reference-1969-mach.yaml", {}),
        ("reference-1969.yaml", {}),
        # max q at the last sample of a trajectory cut by max_time_s
        ("reference-1969-mach.yaml", {"max_time_s": 30.0}),
        # linear steps that do not divide the trajectory's (2.5 and 1.25 to a sample)
        ("reference-1969-mach.yaml", {"roll_step_s": 0.1, "linear_step_s": 0.02}),
        ("reference-1969.yaml", {"roll_step_s": 0.05, "linear_step_s": 0.02}),
    ],
    ids=["mach", "constant", "cut", "step-2.5", "step-1.25"],
)
def test_fused_gives_the_stored_paths_figures_bit_for_bit(config_name, numerics):
    config = with_numerics(load(VehicleConfig, CONFIGS / config_name, []), **numerics)
    batch = make_batch(config, _full_tolerances(config, 150, 11))
    fused, stored = both(batch)
    pd.testing.assert_frame_equal(fused, stored, check_exact=True)
    if "max_time_s" in numerics:  # every trajectory cut: max q at its last step
        assert np.all(fused["t_max_q_s"] == fused["t_max_q_s"].max())


def test_a_vehicle_alone_gives_its_row_of_the_batch(mach_table):
    """A fused block of 64 holds vehicles of different trajectory lengths and max-q steps; each
    gets what it gets alone (and what the stored path gives it)."""
    columns = _full_tolerances(mach_table, 100, 12)
    together = linear.outcomes(make_batch(mach_table, columns))
    assert linear.fused(make_batch(mach_table, columns)) and together["t_max_q_s"].nunique() > 10
    for i in (0, 63, 64, 99):
        alone = make_batch(mach_table, {k: v[i : i + 1] for k, v in columns.items()})
        for table in both(alone):
            pd.testing.assert_frame_equal(together.iloc[i : i + 1].reset_index(drop=True), table, check_exact=True)


def test_batches_on_shared_trajectories_and_long_steps_fly_stored(mach_table):
    rng = np.random.default_rng(1)
    asymmetries = {"asymmetry.cn0": rng.normal(0, 3e-4, 64), "asymmetry.cm0": rng.normal(0, 3e-4, 64)}
    assert not linear.fused(make_batch(mach_table, asymmetries))
    distinct = _full_tolerances(mach_table, 64, 2)
    assert linear.fused(make_batch(mach_table, distinct))
    # a linear step longer than the roll step reads more samples than the fused kernel holds
    long_step = with_numerics(mach_table, roll_step_s=0.02, linear_step_s=0.024)
    assert not linear.fused(make_batch(long_step, distinct))


def test_fused_refuses_a_step_beyond_rk4_stability(mach_table):
    batch = make_batch(with_numerics(mach_table, linear_step_s=0.05), _full_tolerances(mach_table, 64, 3))
    assert linear.fused(batch)
    with pytest.raises(SpecError, match=r"numerics\.linear_step_s.*at most"):
        linear.outcomes(batch)
