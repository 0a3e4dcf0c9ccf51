"""The estimators of P(lock-in) a campaign's `method` names ("designs"), behind one registry as
the roll models are (tolerance.models.registry). The run (tolerance.campaign.runner), its
`--dry-run` (tolerance.campaign.plan) and the gate (tolerance.gate, which the report reads)
call a design through this module alone.

Built in: `monte_carlo` (plain Monte Carlo of the screen; with a truth model, the stratified
multi-fidelity estimate of a fixed budget of truth runs, or of the sequential budget of
truth_samples: auto: tolerance.campaign.monte_carlo) and `importance` (adaptive importance
sampling: tolerance.campaign.importance_design). A design's module holds it as `DESIGN`; adding
one is its module and a line of BUILT_IN, or `register_design(design)` at run time (a test
does: tests/integration/test_design_registry.py).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from tolerance.specs.loading import SpecError
from tolerance.specs.methods import METHODS, as_method

if TYPE_CHECKING:
    import pandas as pd

    from tolerance.campaign.integrity import CheckedRun
    from tolerance.specs.campaign import CampaignSpec
    from tolerance.specs.vehicle import VehicleConfig

BUILT_IN = {"monte_carlo": "tolerance.campaign.monte_carlo", "importance": "tolerance.campaign.importance_design"}
_added: dict[str, Design] = {}


@dataclass(frozen=True)
class ProbabilityResult:
    """One estimate of P(persistent lock-in) at one model's fidelity, as a design gives it.

    method : the design's name. model, fidelity : the model estimated ("truth" or "screen").
    runs : its model runs (every vehicle at screen fidelity); n_lockin : those locked in.
    vehicles : the vehicles screened (the runs, for a design with no screen).
    bound(confidence) : (ci_low, ci_high, effective sample size) at that two-sided confidence.
    rows : its rows of lockin.parquet (a run's; None when read back from a finished run).
    manifest : its blocks of manifest.json (lockin, truth_lockin, ..., files), from a run.
    warnings, detail : the gate's notes beside the verdict, and after a FAIL line (read's).
    basis : what the estimate rests on, in the gate's line ("" for the wording of its fidelity:
        truth runs over screened vehicles, or locked-in vehicles of those screened).
    """

    method: str
    model: str
    fidelity: str
    runs: int
    n_lockin: int
    p_lockin: float
    vehicles: int
    bound: Callable[[float], tuple[float, float, float]]
    rows: pd.DataFrame | None = None
    manifest: dict = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    detail: str = ""
    basis: str = ""


class Design(Protocol):
    """What the tool needs of an estimator: its facts (tolerance.specs.methods.Method, which a
    built-in design subclasses; a design may leave out those whose defaults fit it) and its runs.

    name : the campaign's `method`, and lockin.method of its runs.
    sampled_model(campaign) : the model whose runs it makes first (the screen, or importance
        sampling's model): warmed up before a run, calibrated by --dry-run.
    truth_model(campaign) : the model it runs after it on some of the samples, or None.
    chunked : it draws the campaign's `samples` in chunks (the plan shows them; --resume reuses them).
    weighted, batch_runs(campaign), held_runs(campaign) : optional facts (Method's).
    plan_line(plan) : the dry run's line saying what it runs (plan: tolerance.campaign.plan.run_plan's).
    estimate(campaign, vehicle, todo, truth_runs, calibration) : estimated seconds by phase of a
        run whose chunks `todo` are left, from this machine's timings (plan.Calibration).
    run(campaign, vehicle, run_dir, manifest, how) : the runs into run_dir (the running manifest,
        runner.Execution); its ProbabilityResult with its rows and manifest blocks, which the
        runner writes.
    read(checked, run_dir, screen, fidelity, confidence, threshold, max_disagreement) : the
        estimate of a finished run (integrity.CheckedRun) at `fidelity` (None: the design's
        default), with the gate's warnings and FAIL detail; SpecError when it cannot be gated.
    """

    name: str
    chunked: bool

    def sampled_model(self, campaign: CampaignSpec) -> str: ...

    def truth_model(self, campaign: CampaignSpec) -> str | None: ...

    def plan_line(self, plan: dict) -> str: ...

    def estimate(self, campaign: CampaignSpec, vehicle: VehicleConfig, todo: list[tuple[int, int]], truth_runs: int,
                 calibration) -> dict[str, float]: ...  # fmt: skip

    def run(self, campaign: CampaignSpec, vehicle: VehicleConfig, run_dir: Path, manifest: dict, how) -> ProbabilityResult: ...

    def read(self, checked: CheckedRun, run_dir: Path, screen: str, fidelity: str | None, confidence: float,
             threshold: float, max_disagreement: float) -> ProbabilityResult: ...  # fmt: skip


def bound_from(estimate: Callable[[float], dict], confidence: float, first: dict) -> Callable[[float], tuple[float, float, float]]:
    """ProbabilityResult.bound of an estimate made at any confidence by `estimate(at)` (a dict with
    ci_low, ci_high, effective_sample_size), `first` its value at `confidence`; each computed once."""
    bounds = {confidence: first}

    def bound(at: float) -> tuple[float, float, float]:
        if at not in bounds:
            bounds[at] = estimate(at)
        return bounds[at]["ci_low"], bounds[at]["ci_high"], bounds[at]["effective_sample_size"]

    return bound


def design_names() -> list[str]:
    return [*BUILT_IN, *(n for n in _added if n not in BUILT_IN)]


def register_design(design: Design) -> None:
    """Add (or replace) a design at run time under design.name; campaigns accept `method: <name>`."""
    _added[design.name] = design
    METHODS[design.name] = as_method(design)


def unregister_design(name: str) -> None:
    _added.pop(name, None)
    if name not in BUILT_IN:
        METHODS.pop(name, None)


def get_design(name: str) -> Design:
    """The design `name`; SpecError naming the known ones otherwise."""
    if name in _added:
        return _added[name]
    if name not in BUILT_IN:
        raise SpecError(f"unknown method {name!r}; choose one of: {', '.join(design_names())}")
    return importlib.import_module(BUILT_IN[name]).DESIGN


def design_of(campaign: CampaignSpec) -> Design:
    """The design the campaign's `method` names."""
    return get_design(campaign.method)


def figure(x: float, threshold: float) -> str:
    """x with 3 significant digits, or as many more as it takes to read on the side of the
    threshold it is on (0.0010012 is not "0.001" beside a threshold of 0.001)."""
    for digits in range(3, 17):
        text = f"{x:.{digits}g}"
        if (float(text) < threshold) == (x < threshold) and (float(text) == threshold) == (x == threshold):
            return text
    return repr(x)
