"""The runs of the design `monte_carlo` (tolerance.campaign.monte_carlo): the screen on every
sample in chunks, here and on loky workers (or Dask's), reusing the chunks a killed run
finished, the aggregation into samples.parquet and the probability tables, then the truth runs
where the screen's strata put them (in looks with truth_samples: auto) into truth.parquet."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numba
import numpy as np
import pandas as pd
from tqdm import tqdm

from tolerance.campaign import lockin_table as lt
from tolerance.campaign import runner, store
from tolerance.campaign import truth as truth_phase
from tolerance.campaign.backends import backend_config, run_calls
from tolerance.campaign.multifidelity import effective_sample_size
from tolerance.campaign.phases import Phases
from tolerance.campaign.rounds import run_rounds
from tolerance.campaign.runner import Execution, invocation, run_chunk, run_truth
from tolerance.campaign.sampling import chunk_ranges
from tolerance.campaign.tables import probability_tables
from tolerance.models import get_model, own_workers
from tolerance.models.batch import shared_flight
from tolerance.models.outcome import check_finite
from tolerance.physics.trajectory import FlightConditions
from tolerance.specs.campaign import SAMPLE_ID, CampaignSpec
from tolerance.specs.loading import SpecError
from tolerance.specs.vehicle import VehicleConfig


def run(campaign: CampaignSpec, vehicle: VehicleConfig, run_dir: Path, manifest: dict, how: Execution,
        method: str) -> tuple[pd.DataFrame, dict]:  # fmt: skip
    """The screen on every sample in chunks (reusing the finished ones), the aggregation, and the
    truth runs: (lockin.parquet's rows, the manifest's blocks, its lockin block of `method`)."""
    (run_dir / "chunks").mkdir(exist_ok=True)
    ranges, digest = chunk_ranges(campaign), manifest["config_hash"]
    # absolute: a Dask worker's working directory is not this one (a relative --out would land there)
    paths = [store.chunk_path(run_dir, i).absolute() for i in range(len(ranges))]
    for (a, b), path in zip(ranges, paths):
        problem = store.chunk_problem(path, a, b, digest) if path.exists() else None
        if problem or not path.exists():
            store.discard_chunk(path)
        if problem:
            print(f"note: checkpoint {path} is not used, it is recomputed: {problem}", file=sys.stderr)
    todo = [(r, p) for r, p in zip(ranges, paths) if not p.exists()]
    computed = sum(b - a for (a, b), _ in todo)
    flight = shared_flight(vehicle, campaign.perturbed_fields)
    jobs, backend, phases = how.jobs, how.backend, how.phases
    threads = numba.config.NUMBA_NUM_THREADS if jobs == 1 else max(1, (os.cpu_count() or 1) // jobs)
    client, config = backend_config(backend, how.scheduler)
    # A screen with workers of its own (JSBSim, an external command) runs the chunks here, one by one.
    own = own_workers(get_model(campaign.models.screen, campaign.models.external))
    chunk_jobs = 1 if own else jobs if backend == "loky" else -1
    totals = {"sampling_s": 0.0, "physics_s": 0.0, "writing_s": 0.0}
    reused = len(ranges) - len(todo)
    try:
        with config:
            with phases.phase("chunks_wall_s", "sampling+physics", announce=False) as note:
                bar = tqdm(total=campaign.samples, initial=campaign.samples - computed, unit="veh", unit_scale=True,
                           disable=not phases.show, desc=f"{campaign.name}: sampling+physics")  # fmt: skip
                with bar:
                    calls = [(run_chunk, (campaign, vehicle, a, b, p, flight, threads, digest)) for (a, b), p in todo]
                    for _, done in run_calls(calls, chunk_jobs, backend):
                        bar.update(done["vehicles"])
                        for key in totals:
                            totals[key] += done[key]
                note["detail"] = f"{computed:,} vehicles in {len(todo)} chunks" + (f", {reused} done before" if reused else "")
            with phases.phase("aggregate_s", "aggregation"), store.concatenated_chunks(paths, run_dir / store.SAMPLES) as samples:
                tables = probability_tables(samples, campaign)
            truth = _truth_check(campaign, vehicle, samples, run_dir, jobs, backend, flight, phases)
    finally:
        if client is not None:
            client.close()
    overall = lt.select(tables, lt.OVERALL).iloc[0]
    chunks_s = phases.seconds["chunks_wall_s"]
    block = {
        "files": [store.SAMPLES, store.LOCKIN] + ([] if truth is None else [store.TRUTH]),
        "lockin": {"model": campaign.models.screen, **_figures(overall), "method": method, "model_runs": campaign.samples,
                   "cv": _binomial_cv(overall)},
        "truth_lockin": None if truth is None else truth[1],
        "truth_agreement": None if truth is None else truth[2],
        **invocation(how, totals | {"truth_s": phases.seconds.get("truth_s", 0.0)}, computed, chunks_s),
        "chunks_computed": len(todo),
        "chunks_reused": reused,
    }  # fmt: skip
    rows = lt.stack([tables] + ([] if truth is None else [truth[0]]))
    return rows, block


def _truth_check(campaign, vehicle, samples: pd.DataFrame, run_dir: Path, jobs: int, backend: str,
                 flight: FlightConditions | None, phases: Phases) -> tuple[pd.DataFrame, dict, dict] | None:  # fmt: skip
    """Run the truth model where the screen's strata put its runs (in looks until the gate's
    question is decided, with truth_samples: auto); write truth.parquet; return the truth rows
    of lockin.parquet, the manifest's truth_lockin and truth_agreement."""
    model = campaign.models.truth_model
    if model is None:
        return None
    truth = get_model(model, campaign.models.external)

    def run_rows(rows: np.ndarray) -> pd.DataFrame:
        screened = samples.iloc[rows].reset_index(drop=True)
        # A model with workers of its own (JSBSim's processes, an external command's chunks) takes
        # all its runs at once, in this process: no pool of its own inside one of ours.
        size = max(rows.size, 1) if own_workers(truth) else runner.TRUTH_PIECE  # read here: a test sets it
        pieces = [np.arange(i, min(i + size, rows.size)) for i in range(0, rows.size, size)]
        workers = 1 if own_workers(truth) else max(1, min(jobs, len(pieces))) if backend == "loky" else -1
        threads = numba.config.NUMBA_NUM_THREADS if workers == 1 else 1
        columns = [{f: screened[f].to_numpy()[piece] for f in (SAMPLE_ID, *campaign.perturbed_fields)} for piece in pieces]
        results = dict(run_calls([(run_truth, (truth, vehicle, c, flight, threads)) for c in columns], workers, backend))
        outcomes = pd.concat([results[i] for i in range(len(columns))], ignore_index=True)
        check_finite(outcomes, screened[SAMPLE_ID].to_numpy(), f"of the {model} truth runs")
        return outcomes

    sequential = None
    try:
        if campaign.models.auto:
            with phases.phase("truth_s", f"truth runs ({model}, until the gate's question is decided)") as note:
                plan, outcomes, sequential = run_rounds(samples, campaign, run_rows, phases.say)
                note["detail"] = f"{plan.rows.size:,} runs, {sequential['decision']}"
        else:
            plan = truth_phase.plan(samples, campaign)
            with phases.phase("truth_s", f"truth runs ({plan.rows.size:,} of {model})"):
                outcomes = run_rows(plan.rows)
    except SpecError as exc:  # the screen's work is kept
        raise SpecError(f"{exc} ({run_dir} keeps the screened samples: --resume goes on from them)") from None
    screened = samples.iloc[plan.rows].reset_index(drop=True)
    table = truth_phase.compare(plan, screened, outcomes, campaign.models.screen, model, tuple(campaign.limits))
    store.write_parquet(table, run_dir / store.TRUTH)
    shares = (1.0, 1.0) if sequential is None else (sequential["upper_share"][sequential["look"]],
                                                     sequential["lower_share"][sequential["look"]])  # fmt: skip
    rows = truth_phase.truth_tables(plan, outcomes, campaign, model, shares)
    overall = rows.iloc[0]
    confidence = campaign.gate.confidence
    summary = {"model": model, "runs": int(overall["truth_runs"]), **_figures(overall), "confidence": confidence,
               "method": str(overall["method"]),
               "effective_sample_size": float(effective_sample_size(overall["p_lockin"], overall["ci_high"], confidence)),
               "sequential": sequential}  # fmt: skip
    return rows, summary, truth_phase.agreement(table, campaign.models.screen, model)


def _binomial_cv(overall: pd.Series) -> float | None:
    """CV of a plain Monte Carlo fraction, sqrt((1 - p)/(n p)) (None with no event)."""
    p, n = float(overall["p_lockin"]), float(overall["n"])
    return float(np.sqrt((1 - p) / (n * p))) if p > 0 else None


def _figures(row: pd.Series) -> dict:
    return {"n": int(row["n"]), "n_lockin": int(row["n_lockin"]), **{k: float(row[k]) for k in ("p_lockin", "ci_low", "ci_high")}}
