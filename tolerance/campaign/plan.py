"""`tolerance run --dry-run`: the plan of a run and what it will cost, with nothing written.

The run's own checks (preflight.preflight) and its warm-up (preflight.warm_up: the models' first
calls, where numba compiles or loads the kernels, timed and counted apart), then a calibration
on this machine as it is loaded now: the screen's chunk work (sampling, physics, the parquet
encoding, into memory) and the aggregation at two sizes, and the truth on a few vehicles, each
fitted as fixed + per-vehicle seconds and scaled to the run. The estimate is of a run with
--jobs 1 (the calibration uses every core, as that run does); more jobs spread the same work.
Models with workers of their own (JSBSim, an external command) are not calibrated. Peak memory
is tolerance.specs.limits.memory_estimate. Numba may write its cache (as a run would): the run
directory is not touched.
"""

from __future__ import annotations

import io
import math
import time
from collections.abc import Callable
from pathlib import Path

import numba
import pandas as pd

from tolerance.campaign import store
from tolerance.campaign.extremes import top_altitude_ft
from tolerance.campaign.phases import Phases, kernels
from tolerance.campaign.preflight import preflight, warm_up
from tolerance.campaign.backends import check_scheduler
from tolerance.campaign.designs import design_of, get_design
from tolerance.campaign.runner import TRUTH_PIECE, run_truth, screen_frame
from tolerance.specs.budget import budget_note
from tolerance.campaign.sampling import SEED_BLOCK, chunk_ranges, sample_columns
from tolerance.campaign.tables import probability_tables
from tolerance.models import get_model, own_workers
from tolerance.models.batch import make_batch, shared_flight
from tolerance.specs.campaign import SAMPLE_ID, CampaignSpec
from tolerance.specs.limits import memory_estimate
from tolerance.specs.vehicle import VehicleConfig

MB = 2.0**20
PROBE = 64  # vehicles of the first timed batch, which sizes the calibration
TARGET_S = 0.3  # seconds the larger calibration batch of the screen should take
TRUTH_CALIBRATION = 16  # truth runs of the larger calibration batch
REPEATS = 3  # timings of each calibration batch, the best kept (another job's load is noise)


def run_plan(campaign: CampaignSpec, vehicle: VehicleConfig, run_dir: Path, jobs: int = 1, resume: bool = False,
             backend: str = "loky", scheduler: str | None = None) -> dict:  # fmt: skip
    """The plan of `run_campaign` with these arguments, its estimated seconds and peak memory
    (MB); SpecError where the run would refuse. Writes nothing into run_dir."""
    run_dir = Path(run_dir)
    digest, finished = preflight(campaign, vehicle, run_dir, jobs, resume)
    check_scheduler(backend, scheduler)
    design = design_of(campaign)
    ranges = chunk_ranges(campaign) if design.chunked else []
    done = _reusable(run_dir, ranges, digest) if design.chunked and not finished else []
    truth = design.truth_model(campaign)
    plan = {
        "campaign": campaign.name, "out": str(run_dir), "samples": campaign.samples, "seed": campaign.seed,
        "design": campaign.design, "method": campaign.method, "chunks": len(ranges), "chunk_size": campaign.chunk_size,
        "chunks_done": len(ranges) if finished else len(done), "screen": campaign.models.screen, "truth": truth,
        "truth_runs": campaign.models.truth_budget if truth else 0, "truth_auto": bool(truth) and campaign.models.auto,
        "jobs": jobs, "backend": backend,
        "sampled_model": design.sampled_model(campaign),
        "estimated_peak_mb": memory_estimate(campaign, vehicle, jobs, top_altitude_ft=top_altitude_ft(campaign, vehicle))["peak"] / MB,
        "nothing_to_do": finished is not None,
    }  # fmt: skip
    need, cannot = budget_note(campaign)
    plan |= {"truth_runs_to_pass": need, "can_pass": cannot is None, "cannot_pass": cannot}
    if finished is not None:
        return plan | {"estimated_seconds": 0.0, "estimated_s": {}, "compile_s": 0.0, "kernels_compiled": 0}
    phases = Phases(campaign.name, show=False)
    with kernels(phases) as compiled:
        warm_up(campaign, vehicle)
    estimate = _estimate(campaign, vehicle, [r for i, r in enumerate(ranges) if i not in done], plan["truth_runs"])
    if estimate is not None and not compiled["compiled"]:
        estimate["kernels"] = phases.seconds["compile_s"]  # loading them: the run does the same
    return plan | {
        "estimated_seconds": None if estimate is None else sum(estimate.values()),
        "estimated_s": estimate or {},
        "compile_s": phases.seconds["compile_s"],
        "kernels_compiled": compiled["compiled"],
    }


def _reusable(run_dir: Path, ranges: list[tuple[int, int]], digest: str) -> list[int]:
    """Indices of the chunks a --resume would use (reads only)."""
    paths = [store.chunk_path(run_dir, i) for i in range(len(ranges))]
    return [i for i, ((a, b), p) in enumerate(zip(ranges, paths)) if p.exists() and store.chunk_problem(p, a, b, digest) is None]


def _estimate(campaign: CampaignSpec, vehicle: VehicleConfig, todo: list[tuple[int, int]], truth_runs: int) -> dict | None:
    """Estimated seconds by phase of a run whose chunks `todo` are left (the design's estimate
    from this machine's Calibration); None when a model has workers of its own (not calibrated)."""
    design, external = design_of(campaign), campaign.models.external
    truth = design.truth_model(campaign)
    if own_workers(get_model(design.sampled_model(campaign), external)) or (truth_runs and own_workers(get_model(truth, external))):
        return None
    return design.estimate(campaign, vehicle, todo, truth_runs, Calibration(campaign, vehicle))


class Calibration:
    """Timings on this machine, as loaded now, of the work a design's runs are made of, each
    fitted as fixed + per-vehicle seconds and scaled to the run; the shared trajectory, timed
    once, is part of the first phase."""

    def __init__(self, campaign: CampaignSpec, vehicle: VehicleConfig):
        self.campaign, self.vehicle = campaign, vehicle
        t = time.perf_counter()
        self.flight = shared_flight(vehicle, campaign.perturbed_fields)
        self.flight_s = time.perf_counter() - t
        self._frame = None

    @property
    def frame(self) -> pd.DataFrame:
        """A seed block of screened samples (at most the campaign's)."""
        if self._frame is None:
            self._frame = screen_frame(self.campaign, self.vehicle, 0, min(self.campaign.samples, SEED_BLOCK), self.flight)[0]
        return self._frame

    def chunks(self, todo: list[tuple[int, int]]) -> float:
        """The screen's chunks `todo`: sampling, physics and the parquet encoding."""
        campaign, vehicle, flight = self.campaign, self.vehicle, self.flight
        fixed, each = _linear_cost(*_sized(campaign, lambda n: _chunk_seconds(campaign, vehicle, flight, n)))
        return self.flight_s + len(todo) * fixed + sum(b - a for a, b in todo) * each

    def aggregation(self, samples: int) -> float:
        """The aggregation of `samples` screened samples."""
        frame = self.frame
        fixed, each = _linear_cost(lambda n: _seconds(lambda: _aggregate(frame.iloc[:n], self.campaign)), len(frame))
        return fixed + samples * each

    def truth(self, name: str, runs: int) -> float:
        """`runs` truth runs of model `name`, in pieces of TRUTH_PIECE."""
        model, frame, vehicle = get_model(name, self.campaign.models.external), self.frame, self.vehicle
        columns = {f: frame[f].to_numpy() for f in (SAMPLE_ID, *self.campaign.perturbed_fields)}
        fixed, each = _linear_cost(lambda n: _seconds(lambda: run_truth(model, vehicle, {k: v[:n] for k, v in columns.items()}, self.flight,
                                                                        numba.config.NUMBA_NUM_THREADS)), min(TRUTH_CALIBRATION, len(frame)))  # fmt: skip
        return math.ceil(runs / TRUTH_PIECE) * fixed + runs * each

    def model_runs(self, name: str, runs: int, calls: int) -> float:
        """`runs` runs of model `name` on the nominal distribution, in `calls` calls."""
        model, campaign, vehicle, flight = get_model(name, self.campaign.models.external), self.campaign, self.vehicle, self.flight
        fixed, each = _linear_cost(*_sized(campaign, lambda n: _model_seconds(model, campaign, vehicle, flight, n)))
        return self.flight_s + calls * fixed + runs * each


def _sized(campaign: CampaignSpec, seconds: Callable[[int], float]) -> tuple[Callable[[int], float], int]:
    """(seconds, vehicles of the larger calibration batch): about TARGET_S seconds of work, at
    most a seed block and the campaign's samples, from a timed batch of PROBE."""
    probe = min(PROBE, campaign.samples)
    return seconds, int(min(max(probe, probe * TARGET_S / max(seconds(probe), 1e-9)), SEED_BLOCK, campaign.samples))


def _linear_cost(seconds: Callable[[int], float], n: int) -> tuple[float, float]:
    """(fixed s, s per item) of work timed on n // 4 and n items, the best of REPEATS each (per
    item over n alone when the difference is not positive: a loaded machine's noise)."""
    small = max(1, n // 4)
    t_small, t_big = (min(seconds(size) for _ in range(REPEATS)) for size in (small, n))
    each = (t_big - t_small) / (n - small) if n > small and t_big > t_small else t_big / n
    return max(t_big - each * n, 0.0), each


def _seconds(work: Callable[[], object]) -> float:
    t = time.perf_counter()
    work()
    return time.perf_counter() - t


def _chunk_seconds(campaign: CampaignSpec, vehicle: VehicleConfig, flight, n: int) -> float:
    """A chunk's work on samples [0, n): sampling, physics and the parquet encoding (in memory)."""
    return _seconds(lambda: screen_frame(campaign, vehicle, 0, n, flight)[0].to_parquet(io.BytesIO(), index=False))


def _model_seconds(model, campaign: CampaignSpec, vehicle: VehicleConfig, flight, n: int) -> float:
    """The model's outcomes of samples [0, n) (the nominal distribution)."""
    columns = sample_columns(campaign, 0, n)
    batch = make_batch(vehicle, {f: columns[f] for f in campaign.perturbed_fields})
    return _seconds(lambda: model.outcomes(batch, flight))


def _aggregate(frame: pd.DataFrame, campaign: CampaignSpec) -> None:
    """What the aggregation does with a sample table: its chunks read and written into one file
    (store.concatenated_chunks), the probability tables."""
    data = io.BytesIO()
    frame.to_parquet(data, index=False)
    data.seek(0)
    table = pd.read_parquet(data)
    table.to_parquet(io.BytesIO(), index=False)
    probability_tables(table, campaign)


def plan_lines(plan: dict) -> list[str]:
    """The plan for people."""
    s = plan["estimated_s"]
    head = f"{plan['campaign']}: dry run, nothing written"
    if plan["nothing_to_do"]:
        return [head, f"  {plan['out']} is already complete with this config: the run would recompute nothing"]
    work = (f"  {plan['samples']:,} samples (seed {plan['seed']}, design {plan['design']})"
            + (f" in {plan['chunks']} chunks of up to {plan['chunk_size']:,}" if plan["chunks"] else "")
            + (f", {plan['chunks_done']} already done (--resume)" if plan["chunks_done"] else ""))  # fmt: skip
    models = get_design(plan["method"]).plan_line(plan)
    if plan["cannot_pass"]:
        models += f"\n  the gate cannot pass: {plan['cannot_pass']}"
    at_most = " at most" if plan["truth_auto"] else ""
    cost = ("  estimated time: not calibrated (a model with workers of its own)" if plan["estimated_seconds"] is None else
            f"  estimated time:{at_most} {plan['estimated_seconds']:.1f} s on this machine as loaded now, with --jobs 1 ("
            + ", ".join(f"{k} {v:.1f} s" for k, v in s.items()) + ")")  # fmt: skip
    compiled = (f"  kernels: {plan['kernels_compiled']} compiled now in {plan['compile_s']:.1f} s (the numba cache was cold;"
                " the run will load them)" if plan["kernels_compiled"] else
                f"  kernels: loaded from the numba cache in {plan['compile_s']:.1f} s")  # fmt: skip
    return [head, work, models, f"  jobs {plan['jobs']} ({plan['backend']}); would write {plan['out']}", cost,
            f"  estimated peak memory: {plan['estimated_peak_mb']:,.0f} MB", compiled]  # fmt: skip
