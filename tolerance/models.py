"""The two roll models behind one interface: `outcomes(batch)`, `simulate(batch, index)`,
`evaluator(config)`."""

from __future__ import annotations

import importlib
from types import ModuleType

MODELS = {"analytical": "tolerance.analytical", "sixdof": "tolerance.sixdof"}


def get_model(name: str) -> ModuleType:
    return importlib.import_module(MODELS[name])
