"""A design study: every design point run as the campaign itself, then compared with the baseline.

Each point (tolerance.campaign.design.point_spec) is a complete run directory under
OUT/points/NN (resumable, verified like any run); the baseline design, the campaign as given,
is OUT/points/base. The figures of a point are read from its files:

- at the answer's fidelity (the truth model when the campaign has one, else the screen):
  P(lock-in), P(each limit) and P(any bad outcome) = P(lock-in or any limit), with one-sided
  bounds at the campaign's confidence; with a truth model, P(bad) is the stratified estimate
  of the event in the point's own strata, its bounds those the gate takes (at the stopping
  look's share of the error with truth_samples: auto);
- the difference to the baseline design, at the screen's fidelity, from the paired outcomes
  of the same sampled vehicles (design.paired_difference).

The answer is the grid point that minimises the objective's estimate; `refine` narrows it by a
golden-section search between the best point's neighbours (one variable), and a confirming
run with another seed re-estimates the chosen design on fresh vehicles.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from tolerance.campaign import sequential as seq
from tolerance.campaign import lockin_table as lt
from tolerance.campaign import store
from tolerance.campaign.integrity import read_table
from tolerance.campaign.design import Variable, check_range, grid, nominal_values, paired_difference, point_spec
from tolerance.campaign.tables import clopper_pearson, outcome_events
from tolerance.physics.classify import PERSISTENT_LOCKIN
from tolerance.specs.campaign import SAMPLE_ID, CampaignSpec
from tolerance.specs.loading import SpecError
from tolerance.specs.methods import method_of
from tolerance.specs.vehicle import VehicleConfig

OBJECTIVES = ("p_bad", "p_lockin")
REFINE_STEPS = 6  # golden-section evaluations: the bracket shrinks to 0.618^6 = 5.6 % of two grid steps
CONFIRM_KEY = 2**32 - 5  # the confirming run's seed: SeedSequence((seed, CONFIRM_KEY)) of the campaign's


@dataclass
class Figure:
    """A probability with its one-sided bounds, and the model whose fidelity it is at."""

    p: float
    ci_low: float
    ci_high: float
    model: str


@dataclass
class Point:
    """One design point's answer; `values` by variable path, `run_dir` where its run lies."""

    values: dict[str, float]
    run_dir: str
    lockin: Figure
    bad: Figure
    limits: dict[str, Figure]
    delta_vs_base: Figure | None
    runs: int

    def objective(self, name: str) -> float:
        return {"p_bad": self.bad, "p_lockin": self.lockin}[name].p


@dataclass
class Study:
    """The grid's points in order, the baseline design, the best point, its confirming run."""

    campaign: str
    variables: list[Variable]
    objective: str
    base: Point
    points: list[Point]
    best: Point
    confirmation: Point | None
    runs: int

    def as_json(self) -> dict:
        def point(p: Point | None):
            if p is None:
                return None
            limits = {k: asdict(v) for k, v in p.limits.items()}
            return {"values": p.values, "p_lockin": p.lockin.p, "ci_low": p.lockin.ci_low, "ci_high": p.lockin.ci_high,
                    "model": p.lockin.model, "p_bad": p.bad.p, "p_bad_ci_low": p.bad.ci_low,
                    "p_bad_ci_high": p.bad.ci_high, "p_limits": limits, "delta_vs_base": None if p.delta_vs_base is None else asdict(p.delta_vs_base),
                    "runs": p.runs, "run_dir": p.run_dir}  # fmt: skip

        return {"campaign": self.campaign, "model": self.base.lockin.model, "objective": self.objective,
                "variables": [asdict(v) for v in self.variables], "base": point(self.base),
                "points": [point(p) for p in self.points], "best": point(self.best),
                "confirmation": point(self.confirmation), "runs": self.runs}  # fmt: skip


def _events(samples: pd.DataFrame, campaign: CampaignSpec, prefix: str = "") -> dict[str, np.ndarray]:
    """Per vehicle (or truth run): lockin, each limit, and bad (any of them), as bool arrays."""
    frame = samples.rename(columns=lambda c: c.removeprefix(prefix)) if prefix else samples
    codes, limits = outcome_events(frame, campaign)
    events = {"lockin": codes == PERSISTENT_LOCKIN, **limits}
    events["bad"] = np.logical_or.reduce(list(events.values()))
    return events


def _screen_figures(events: dict[str, np.ndarray], model: str, confidence: float) -> dict[str, Figure]:
    out = {}
    for name, event in events.items():
        low, high = clopper_pearson(int(event.sum()), event.size, confidence)
        out[name] = Figure(float(event.mean()), low, high, model)
    return out


def _truth_figures(run_dir: Path, manifest: dict, campaign: CampaignSpec, model: str) -> dict[str, Figure]:
    """Each event at the truth's fidelity, from the point's strata and truth runs (files verified
    against the point's manifest)."""
    tables = read_table(run_dir, manifest, store.LOCKIN)
    strata = lt.select(tables, lt.STRATA, model).sort_values("bin")
    truth = read_table(run_dir, manifest, store.TRUTH)
    events = _events(truth, campaign, prefix=f"{model}_")
    stratum = truth["stratum"].to_numpy()
    size, runs = strata["n"].to_numpy(), strata["truth_runs"].to_numpy()
    # with truth_samples: auto, each bound at its share of the error at the look the rounds
    # stopped at, as the gate takes P(lock-in)
    upper, lower = seq.stopped_shares((manifest.get("truth_lockin") or {}).get("sequential"))
    out = {}
    for name, event in events.items():
        k = np.bincount(stratum[event], minlength=size.size)
        est = seq.look_bounds(size, runs, k, campaign.gate.confidence, upper, lower)
        out[name] = Figure(float(est["p"]), float(est["low"]), float(est["high"]), model)
    return out


Runner = Callable[[CampaignSpec, VehicleConfig, Path], dict]


def _evaluate(campaign: CampaignSpec, vehicle: VehicleConfig, values: dict[str, float], run_dir: Path, run: Runner,
              base_bad: np.ndarray | None) -> tuple[Point, np.ndarray]:  # fmt: skip
    """Run one point and read its figures; `base_bad` the baseline's bad-outcome events of the
    same vehicles (None: the point flies other vehicles, no paired difference)."""
    manifest = run(campaign, vehicle, run_dir)
    samples = read_table(run_dir, manifest, store.SAMPLES).sort_values(SAMPLE_ID, kind="stable")
    events = _events(samples, campaign)
    truth = campaign.models.truth_model
    if truth is None:
        figures = _screen_figures(events, campaign.models.screen, campaign.gate.confidence)
    else:
        figures = _truth_figures(run_dir, manifest, campaign, truth)
    delta = None
    if base_bad is not None:
        delta = Figure(*paired_difference(events["bad"], base_bad, campaign.gate.confidence), campaign.models.screen)
    runs = int(manifest["samples"]) + int((manifest.get("truth_lockin") or {}).get("runs", 0))
    limits = {name: figures[name] for name in campaign.limits}
    return Point(values, str(run_dir), figures["lockin"], figures["bad"], limits, delta, runs), events["bad"]


def run_study(campaign: CampaignSpec, vehicle: VehicleConfig, variables: list[Variable], points: int, out: Path,
              run: Runner, objective: str = "p_bad", refine: bool = False,
              say: Callable[[str], None] = lambda line: None) -> Study:  # fmt: skip
    """The design study of `variables` on a grid of `points` per variable (module note); each
    point's campaign is run by `run(campaign, vehicle, run_dir)` -> manifest."""
    if objective not in OBJECTIVES:
        raise SpecError(f"--objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    if not method_of(campaign).chunked:
        raise SpecError("tolerance design compares plain Monte Carlo samples point by point (common random numbers); "
                        "run it with method: monte_carlo (--set method=monte_carlo)")
    if refine and len(variables) != 1:
        raise SpecError("--refine searches along one variable: give one --vary with it")
    for v in variables:
        check_range(vehicle, v)
    values = grid(variables, points)
    specs = [point_spec(campaign, vehicle, v, variables, f"{campaign.name}-design-{i:02d}") for i, v in enumerate(values)]
    say(f"baseline design ({campaign.name} as given)")
    base, base_bad = _evaluate(campaign, vehicle, nominal_values(campaign, vehicle, variables), out / "points" / "base",
                               run, None)  # fmt: skip
    base.delta_vs_base = Figure(0.0, 0.0, 0.0, campaign.models.screen)
    done = []
    for i, ((spec, at), v) in enumerate(zip(specs, values)):
        say(f"design point {i + 1} of {len(values)}: " + ", ".join(f"{p} = {x:.4g}" for p, x in v.items()))
        done.append(_evaluate(spec, at, v, out / "points" / f"{i:02d}", run, base_bad)[0])
    best = min(done, key=lambda p: p.objective(objective))
    extra: list[Point] = []
    if refine:
        best, extra = _refine(campaign, vehicle, variables[0], values, done, objective, out, run, base_bad, say)
    confirmation = _confirm(campaign, vehicle, variables, best, out, run, say)
    runs = base.runs + sum(p.runs for p in done + extra) + confirmation.runs
    return Study(campaign.name, variables, objective, base, done + extra, best, confirmation, runs)


def _refine(campaign, vehicle, variable: Variable, values, done: list[Point], objective, out: Path, run: Runner,
            base_bad, say) -> tuple[Point, list[Point]]:  # fmt: skip
    """Golden-section search of the objective between the best grid point's neighbours."""
    xs = [v[variable.path] for v in values]
    i = int(np.argmin([p.objective(objective) for p in done]))
    lo, hi = xs[max(i - 1, 0)], xs[min(i + 1, len(xs) - 1)]
    found: list[Point] = []

    def f(x: float) -> Point:
        spec, at = point_spec(campaign, vehicle, {variable.path: x}, [variable], f"{campaign.name}-refine-{len(found):02d}")
        say(f"refining: {variable.path} = {x:.5g}")
        point = _evaluate(spec, at, {variable.path: x}, out / "points" / f"refine-{len(found):02d}", run, base_bad)[0]
        found.append(point)
        return point

    g = (math.sqrt(5) - 1) / 2
    c, d = hi - g * (hi - lo), lo + g * (hi - lo)
    fc, fd = f(c), f(d)
    for _ in range(REFINE_STEPS - 2):
        if fc.objective(objective) <= fd.objective(objective):
            hi, d, fd = d, c, fc
            c = hi - g * (hi - lo)
            fc = f(c)
        else:
            lo, c, fc = c, d, fd
            d = lo + g * (hi - lo)
            fd = f(d)
    return min(done + found, key=lambda p: p.objective(objective)), found


def _confirm(campaign, vehicle, variables, best: Point, out: Path, run: Runner, say) -> Point:
    """The chosen design re-run on fresh vehicles (another seed): its estimate is not the
    minimum of many noisy ones."""
    seed = int(np.random.SeedSequence((campaign.seed, CONFIRM_KEY)).generate_state(1)[0])
    spec, at = point_spec(campaign.model_copy(update={"seed": seed}), vehicle, best.values, variables,
                          f"{campaign.name}-design-confirmation")  # fmt: skip
    say("confirming run at the chosen design: " + ", ".join(f"{p} = {x:.4g}" for p, x in best.values.items()))
    return _evaluate(spec, at, dict(best.values), out / "points" / "confirmation", run, None)[0]
