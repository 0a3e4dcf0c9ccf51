"""Run a campaign: sample in chunks, run the screen model on joblib workers, aggregate, run the
truth model on the samples the screen's strata choose (tolerance.campaign.truth), and write
the run directory (tolerance.campaign.store).

The runner orchestrates; it computes nothing itself. Every chunk's samples come from its
seed blocks (tolerance.campaign.sampling), so the files do not depend on --jobs, the backend,
or the order in which chunks finish; a killed run resumes from its finished chunks, which are
removed once the manifest says the run is complete. Each phase (the kernels, sampling+physics,
aggregation, the truth runs) is timed for the manifest and shown on a terminal
(tolerance.campaign.phases); the figures are of this invocation's work only.
"""

from __future__ import annotations

import os
import resource
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from tqdm import tqdm

from tolerance.models.batch import make_batch, shared_flight
from tolerance.campaign import integrity, store
from tolerance.campaign.backends import backend_config, check_scheduler
from tolerance.campaign.rare_event import importance_lockin
from tolerance.campaign.rounds import run_rounds
from tolerance.campaign.sampling import chunk_ranges, sample_columns
from tolerance.campaign import truth as truth_phase
from tolerance.campaign.multifidelity import effective_sample_size
from tolerance.campaign.phases import Phases, kernels
from tolerance.campaign.preflight import check_dir, preflight, warm_up
from tolerance.campaign.tables import probability_tables
from tolerance.models import RollModel, get_model, own_workers, sample_outcomes
from tolerance.models.represented import blind_screen
from tolerance.models.outcome import check_finite
from tolerance.physics.trajectory import FlightConditions
from tolerance.specs.budget import budget_note
from tolerance.specs.campaign import SAMPLE_ID, CampaignSpec
from tolerance.specs.loading import SpecError
from tolerance.specs.vehicle import VehicleConfig

def screen_frame(campaign: CampaignSpec, vehicle: VehicleConfig, start: int, stop: int,
                 flight: FlightConditions | None) -> tuple[pd.DataFrame, float, float]:  # fmt: skip
    """Samples [start, stop) and their screen outcomes, one row per vehicle, with the seconds of
    the sampling and of the physics; a vehicle whose outcome is not finite stops the run
    (SpecError)."""
    t0 = time.perf_counter()
    columns = sample_columns(campaign, start, stop)
    t1 = time.perf_counter()
    batch = make_batch(vehicle, {f: columns[f] for f in campaign.perturbed_fields}, ids=columns[SAMPLE_ID])
    screen = get_model(campaign.models.screen, campaign.models.external)
    outcomes = sample_outcomes(screen, batch, flight, columns[SAMPLE_ID])
    check_finite(outcomes, columns[SAMPLE_ID], f"of samples {start}..{stop - 1}")
    return pd.concat([pd.DataFrame(columns), outcomes], axis=1), t1 - t0, time.perf_counter() - t1


def run_chunk(
    campaign: CampaignSpec, vehicle: VehicleConfig, start: int, stop: int, path: Path,
    flight: FlightConditions | None, threads: int, digest: str,
) -> dict[str, float]:  # fmt: skip
    """Sample vehicles [start, stop), run the screen model, write the chunk file and its record;
    a vehicle whose outcome is not finite stops the run (SpecError) with nothing written."""
    numba.set_num_threads(threads)
    frame, sampling_s, physics_s = screen_frame(campaign, vehicle, start, stop, flight)
    t = time.perf_counter()
    store.write_chunk(frame, path, start, stop, digest)
    return {"vehicles": stop - start, "sampling_s": sampling_s, "physics_s": physics_s, "writing_s": time.perf_counter() - t}


# Truth runs go to the workers in pieces of this many, whatever --jobs: the same batches, the same
# results (a model with workers of its own takes them all at once).
TRUTH_PIECE = 128


def run_truth(model: RollModel, vehicle: VehicleConfig, columns: dict[str, np.ndarray], flight: FlightConditions | None,
              threads: int) -> pd.DataFrame:  # fmt: skip
    """The truth's outcomes of one piece: `columns` the sample ids and perturbed fields."""
    numba.set_num_threads(threads)
    fields = {f: values for f, values in columns.items() if f != SAMPLE_ID}
    return sample_outcomes(model, make_batch(vehicle, fields), flight, columns[SAMPLE_ID])


def run_campaign(
    campaign: CampaignSpec,
    vehicle: VehicleConfig,
    run_dir: Path,
    jobs: int = 1,
    resume: bool = False,
    backend: str = "loky",
    scheduler: str | None = None,
    progress: bool | None = None,
    keep_chunks: bool = False,
) -> dict:
    """Run (or finish, with resume) the campaign into run_dir, holding its lock; returns the
    manifest. chunks/ is removed once the manifest says complete, unless keep_chunks. With
    resume, a complete run is left as it is (no file touched) and its manifest returned with
    `nothing_to_do` True. Phases are shown on stderr when `progress` (default: a terminal)."""
    started = time.perf_counter()
    run_dir = Path(run_dir)
    check_scheduler(backend, scheduler)
    digest, finished = preflight(campaign, vehicle, run_dir, jobs, resume)
    if finished is not None:
        return {**finished, "nothing_to_do": True}
    phases = Phases(campaign.name, sys.stderr.isatty() if progress is None else progress)
    cannot = budget_note(campaign)[1]
    if cannot:  # before any work, with the phases (validate and --dry-run say it always)
        phases.say(f"note: the gate cannot pass: {cannot}")
    with kernels(phases) as compiled:
        warm_up(campaign, vehicle)
    run_dir.mkdir(parents=True, exist_ok=True)
    with store.run_lock(run_dir):
        finished = check_dir(run_dir, campaign, vehicle, digest, resume)  # again: another run may have come first
        if finished is not None:
            return {**finished, "nothing_to_do": True}
        store.sweep_temporaries(run_dir)  # left by a run killed mid-write
        run = _run_importance if campaign.method == "importance" else _run
        manifest = run(campaign, vehicle, run_dir, _first_manifest(campaign, vehicle, run_dir, digest),
                       Execution(jobs, backend, scheduler, phases, started, compiled["compiled"]))  # fmt: skip
        if not keep_chunks:
            _remove_chunks(run_dir)
    return manifest


@dataclass(frozen=True)
class Execution:
    """How this invocation runs: workers, backend, its phases, when it started (perf_counter
    s) and the kernels its first calls compiled."""

    jobs: int
    backend: str
    scheduler: str | None
    phases: Phases
    started: float
    compiled: int


def _first_manifest(campaign: CampaignSpec, vehicle: VehicleConfig, run_dir: Path, digest: str) -> dict:
    """The manifest of a running run, written before any work: a run killed at any moment
    leaves either an empty directory or one that --resume recognises."""
    manifest = {
        "tool": store.TOOL,
        "config_hash": digest,
        "campaign": campaign.name,
        "samples": campaign.samples,
        "seed": campaign.seed,
        "design": campaign.design,
        "chunk_size": campaign.chunk_size,
        "gate": campaign.gate.model_dump(),
        # the resolved inputs, so that reports can re-fly any sample (tolerance.campaign.store.run_inputs)
        # and a refused --resume can name the fields that differ (store.config_differences)
        "campaign_spec": campaign.model_dump(mode="json"),
        "vehicle_spec": vehicle.model_dump(mode="json"),
        # fields the screen leaves out, the truth giving the answer (tolerance.models.represented)
        "screen_blind_to": list(blind_screen(campaign, vehicle)),
        "versions": store.dependency_versions(),
        "status": "running",
    }
    store.write_json(manifest, run_dir / store.MANIFEST)
    return manifest


def _remove_chunks(run_dir: Path) -> None:
    try:
        store.remove_chunks(run_dir)
    except OSError as exc:  # the run is complete all the same
        print(f"tolerance run: note: {run_dir / 'chunks'} could not be removed ({exc.strerror or exc}); the run is "
              "complete without it: delete it", file=sys.stderr)  # fmt: skip


def _run(campaign, vehicle, run_dir: Path, manifest: dict, how: Execution) -> dict:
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
                    tasks = (delayed(run_chunk)(campaign, vehicle, a, b, p, flight, threads, digest) for (a, b), p in todo)
                    for done in Parallel(n_jobs=chunk_jobs, return_as="generator_unordered")(tasks):
                        bar.update(done["vehicles"])
                        for key in totals:
                            totals[key] += done[key]
                note["detail"] = f"{computed:,} vehicles in {len(todo)} chunks" + (f", {reused} done before" if reused else "")
            with phases.phase("aggregate_s", "aggregation"):
                samples = store.concatenate_chunks(paths, run_dir / store.SAMPLES)
                tables = probability_tables(samples, campaign)
            truth = _truth_check(campaign, vehicle, samples, run_dir, jobs, backend, flight, phases)
            store.write_parquet(tables if truth is None else pd.concat([tables, truth[0]], ignore_index=True),
                                run_dir / store.LOCKIN)  # fmt: skip
    finally:
        if client is not None:
            client.close()
    overall = tables[tables["table"] == "overall"].iloc[0]
    chunks_s = phases.seconds["chunks_wall_s"]
    manifest.update(
        status="complete",
        files=[store.SAMPLES, store.LOCKIN] + ([] if truth is None else [store.TRUTH]),
        lockin={"model": campaign.models.screen, **_figures(overall), "method": "monte_carlo", "model_runs": campaign.samples,
                "cv": _binomial_cv(overall)},
        truth_lockin=None if truth is None else truth[1],
        truth_agreement=None if truth is None else truth[2],
        **_invocation(how, totals | {"truth_s": phases.seconds.get("truth_s", 0.0)}, computed, chunks_s),
        chunks_computed=len(todo),
        chunks_reused=reused,
    )
    store.write_json(integrity.seal(manifest, run_dir), run_dir / store.MANIFEST)
    return manifest


def _invocation(how: Execution, timings: dict[str, float], computed: int, model_s: float) -> dict:
    """The manifest's figures of this invocation: `timings_s` (the phases' wall times; sampling_s,
    physics_s and writing_s summed over workers), `vehicles_computed` (screened here, not
    reused), `vehicles_per_s` (of those, over the sampling+physics phase; None when none was),
    `kernels_compiled`, `peak_rss_mb`."""
    seconds = how.phases.seconds
    return {
        "timings_s": {"compile_s": seconds["compile_s"], "chunks_wall_s": model_s, "aggregate_s": seconds.get("aggregate_s", 0.0),
                      **timings, "total_s": time.perf_counter() - how.started},  # fmt: skip
        "vehicles_computed": computed,
        "vehicles_per_s": computed / model_s if computed and model_s > 0 else None,
        "kernels_compiled": how.compiled,
        "peak_rss_mb": max(resource.getrusage(who).ru_maxrss for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)) / 1024,
    }


def _run_importance(campaign: CampaignSpec, vehicle: VehicleConfig, run_dir: Path, manifest: dict, how: Execution) -> dict:
    """`method: importance`: the importance-sampling phase in place of the chunks and the truth
    phase (in one process, the model on all cores), on the screen or the truth model
    (`importance.model`); every run with its stage and weight, the proposal and the levels, and
    the weighted estimate as the overall row of lockin.parquet."""
    model = campaign.importance_model
    if campaign.models.truth_model is not None and model != campaign.models.truth_model:
        print(f"tolerance run: note: method importance runs {model!r} only; the truth model {campaign.models.truth!r} "
              "is not run (importance.model: truth samples it instead)", file=sys.stderr)  # fmt: skip
    with how.phases.phase("physics_s", f"importance sampling ({model})") as note:
        result = importance_lockin(campaign, vehicle, model)
        note["detail"] = f"{result.runs:,} runs"
    e = result.estimate
    with how.phases.phase("writing_s", "writing"):
        store.write_parquet(result.samples, run_dir / store.SAMPLES)
        overall = {"table": "overall", "bin": 0, "model": model, "method": "importance", "n": e.n, "truth_runs": 0,
                   **{k: getattr(e, k) for k in ("n_events", "p", "ci_low", "ci_high", "cv", "variance", "ess_events")},
                   "defensive": campaign.importance.defensive}  # fmt: skip
        overall |= {"n_lockin": overall.pop("n_events"), "p_lockin": overall.pop("p")}
        store.write_parquet(pd.DataFrame([overall]), run_dir / store.LOCKIN)
        store.write_json({"proposal": result.proposal.as_dict(), "levels": result.levels.to_dict(orient="records"),
                          "diagnostics": result.diagnostics.as_dict()}, run_dir / store.PROPOSAL)  # fmt: skip
    fidelity = "truth" if model == campaign.models.truth else "screen"
    seconds = how.phases.seconds
    manifest.update(
        status="complete",
        files=[store.SAMPLES, store.LOCKIN, store.PROPOSAL],
        lockin={"model": model, "fidelity": fidelity, "n": e.n, "n_lockin": e.n_events, "p_lockin": e.p, "ci_low": e.ci_low,
                "ci_high": e.ci_high, "method": "importance", "model_runs": result.runs,
                "cv": e.cv if np.isfinite(e.cv) else None, "variance": e.variance, "defensive": campaign.importance.defensive,
                "ess_events": e.ess_events, "converged": result.converged,
                "diagnostics": result.diagnostics.as_dict()},  # fmt: skip
        truth_lockin=None,
        truth_agreement=None,
        **_invocation(how, {"sampling_s": 0.0, "physics_s": seconds["physics_s"], "writing_s": seconds["writing_s"],
                            "truth_s": 0.0}, result.runs, seconds["physics_s"]),  # fmt: skip
    )
    store.write_json(integrity.seal(manifest, run_dir), run_dir / store.MANIFEST)
    return manifest


def _binomial_cv(overall: pd.Series) -> float | None:
    """CV of a plain Monte Carlo fraction, sqrt((1 - p)/(n p)) (None with no event)."""
    p, n = float(overall["p_lockin"]), float(overall["n"])
    return float(np.sqrt((1 - p) / (n * p))) if p > 0 else None


def _figures(row: pd.Series) -> dict:
    return {"n": int(row["n"]), "n_lockin": int(row["n_lockin"]), **{k: float(row[k]) for k in ("p_lockin", "ci_low", "ci_high")}}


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
        size = max(rows.size, 1) if own_workers(truth) else TRUTH_PIECE
        pieces = [np.arange(i, min(i + size, rows.size)) for i in range(0, rows.size, size)]
        workers = 1 if own_workers(truth) else max(1, min(jobs, len(pieces))) if backend == "loky" else -1
        threads = numba.config.NUMBA_NUM_THREADS if workers == 1 else 1
        columns = [{f: screened[f].to_numpy()[piece] for f in (SAMPLE_ID, *campaign.perturbed_fields)} for piece in pieces]
        results = Parallel(n_jobs=workers)(delayed(run_truth)(truth, vehicle, c, flight, threads) for c in columns)
        outcomes = pd.concat(results, ignore_index=True)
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
