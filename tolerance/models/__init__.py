"""Roll models behind one interface (tolerance.models.registry): the analytical program, the
6-DOF, and whatever else is registered; the batch of vehicles they run and their outcome table."""

from tolerance.models.registry import (
    DEFAULT_MODEL,
    RollModel,
    compiles_alone,
    evaluator,
    get_model,
    model_names,
    own_workers,
    register,
    sample_outcomes,
    unregister,
)

__all__ = ["DEFAULT_MODEL", "RollModel", "compiles_alone", "evaluator", "get_model", "model_names", "own_workers",
           "register", "sample_outcomes", "unregister"]  # fmt: skip
