"""The two roll models behind one interface: `outcomes(batch, flight=None)` and
`simulate(batch, index) -> (history, outcome)`; `evaluator(name, config)` for searches."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from types import ModuleType

import pandas as pd

from tolerance.batch import Batch, flight_conditions, make_batch
from tolerance.specs.vehicle import VehicleConfig

MODELS = {"analytical": "tolerance.analytical", "sixdof": "tolerance.sixdof"}


def get_model(name: str) -> ModuleType:
    return importlib.import_module(MODELS[name])


def evaluator(name: str, config: VehicleConfig) -> Callable[[Batch], pd.DataFrame]:
    """`outcomes` of the model for batches built on `config` (tolerance.critical), the
    point-mass trajectory computed once for the batches that fly the config's own."""
    model = get_model(name)
    flight = flight_conditions(make_batch(config))

    def evaluate(batch: Batch) -> pd.DataFrame:
        return model.outcomes(batch, flight if batch.on_base_trajectory else None)

    return evaluate
