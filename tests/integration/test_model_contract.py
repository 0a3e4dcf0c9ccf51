"""The contract every registered roll model keeps, run over `model_names()` (a model added to the
registry is checked with no line here changing; those that need an extra or a user's
simulation skip when it is absent): the outcome table's columns, one row per vehicle; figures
that do not depend on the batch a vehicle flies in, its place in it or the number of threads;
`simulate` agreeing with `outcomes`; declared fields that are fields of a vehicle."""

from __future__ import annotations

import fnmatch
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tolerance.models import get_model, model_names, own_workers
from tolerance.models.batch import make_batch
from tolerance.specs import VehicleConfig, load
from tolerance.specs.loading import SpecError
from tolerance.specs.vehicle import field_info, numeric_fields

from ..conftest import numba_threads

REFERENCE = Path(__file__).resolve().parents[2] / "configs" / "reference-1969.yaml"

# Vehicles: more than a kernel block (256), so that splitting the batch moves vehicles between
# blocks; a model with workers of its own (JSBSim's processes, seconds a vehicle) flies a few.
N = 300
FEW = 3


def model_or_skip(name: str):
    try:
        return get_model(name)
    except (SpecError, ImportError) as exc:  # jsbsim not installed, no external simulation described
        pytest.skip(f"{name}: {exc}")


@pytest.fixture(scope="module")
def batch():
    config = load(VehicleConfig, REFERENCE, ["asymmetry.cn0=0", "asymmetry.cm0=0"])
    rng = np.random.default_rng(19)
    return make_batch(config, {"asymmetry.cn0": rng.normal(0.0, 3e-4, N), "asymmetry.cm0": rng.normal(0.0, 3e-4, N),
                               "entry.roll_rate_rad_s": rng.uniform(5.0, 20.0, N)})  # fmt: skip


@pytest.fixture(scope="module")
def flown():
    """Each model's outcome table of the batch, flown once for the module."""
    return {}


def vehicles(name, batch):
    return batch.take(np.arange(FEW)) if own_workers(model_or_skip(name)) else batch


def outcomes_of(name, batch, flown):
    if name not in flown:
        flown[name] = model_or_skip(name).outcomes(vehicles(name, batch))
    return flown[name]


@pytest.mark.parametrize("name", model_names())
def test_one_row_per_vehicle_with_the_outcome_columns(name, batch, flown):
    table = outcomes_of(name, batch, flown)
    analytical = outcomes_of("analytical", batch, flown)
    assert list(table.columns) == list(analytical.columns) and len(table) == vehicles(name, batch).n
    assert table["roll_class"].notna().all() and np.isfinite(table["delta_p_max_q_rad_s"]).all()


@pytest.mark.parametrize("name", model_names())
def test_a_vehicle_does_not_depend_on_its_batch_its_place_or_the_threads(name, batch, flown):
    model, table, flying = model_or_skip(name), outcomes_of(name, batch, flown), vehicles(name, batch)
    order = np.arange(flying.n)[::-1]
    pieces = [order[: flying.n // 3], order[flying.n // 3 :]]
    parts = pd.concat([model.outcomes(flying.take(rows)) for rows in pieces], ignore_index=True)
    pd.testing.assert_frame_equal(parts, table.iloc[order].reset_index(drop=True))  # to the bit
    if own_workers(model):
        return  # its processes, not numba's threads
    with numba_threads(1):
        alone = model.outcomes(batch)
    pd.testing.assert_frame_equal(alone, table)


@pytest.mark.parametrize("name", model_names())
def test_simulate_agrees_with_outcomes(name, batch, flown):
    model, table = model_or_skip(name), outcomes_of(name, batch, flown)
    for i in (0, len(table) - 1):
        history, row = model.simulate(vehicles(name, batch), i)
        assert row["roll_class"] == table["roll_class"].iloc[i]
        assert row["delta_p_max_q_rad_s"] == pytest.approx(table["delta_p_max_q_rad_s"].iloc[i], rel=1e-9, abs=1e-12)
        assert {"t_s", "p_rad_s", "p_cr_rad_s", "mach"} <= set(history.columns) and len(history) > 1


@pytest.mark.parametrize("name", model_names())
def test_declared_fields_are_fields_of_a_vehicle(name):
    model = model_or_skip(name)
    config = load(VehicleConfig, REFERENCE, ["earth.model=spherical"])  # its radius a field too
    fields = list(numeric_fields(config))
    assert model.represents, f"{name} declares no field"
    for pattern in (*model.represents, *getattr(model, "settles", ())):
        assert is_field(config, fields, pattern), f"{name} declares {pattern!r}, which matches no field of a vehicle"


def is_field(config, fields: list[str], pattern: str) -> bool:
    """A pattern matches a numeric field, or names one (an optional field may be unset)."""
    if any(c in pattern for c in "*?["):
        return bool(fnmatch.filter(fields, pattern))
    try:
        field_info(config, pattern)
    except (AttributeError, KeyError, IndexError):
        return False
    return True
