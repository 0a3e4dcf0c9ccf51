"""Run a campaign: its checks and warm-up, then its design (tolerance.campaign.designs: plain
Monte Carlo in chunks, here and on workers (tolerance.campaign.workers), with the truth runs
the screen's strata choose, or importance sampling), whose rows and manifest blocks the runner
writes into the run directory (tolerance.campaign.store); the pieces every design runs on (a
chunk, a truth piece, the invocation's figures).

The runner orchestrates; it computes nothing itself. Every chunk's samples come from its
seed blocks (tolerance.campaign.sampling), so the files do not depend on --jobs, the backend,
or the order in which chunks finish; a killed run resumes from its finished chunks, which are
removed once the manifest says the run is complete. Each phase (the kernels, sampling+physics,
aggregation, the truth runs) is timed for the manifest and shown on a terminal
(tolerance.campaign.phases); the figures are of this invocation's work only.
"""

from __future__ import annotations

import resource
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np
import pandas as pd

from tolerance.campaign import integrity, store
from tolerance.campaign.backends import check_scheduler
from tolerance.campaign.designs import design_of
from tolerance.campaign.phases import Phases, kernels
from tolerance.campaign.preflight import check_dir, preflight, warm_up
from tolerance.campaign.sampling import sample_columns
from tolerance.models import RollModel, get_model, sample_outcomes
from tolerance.models.batch import make_batch
from tolerance.models.outcome import check_finite
from tolerance.models.represented import blind_screen
from tolerance.physics.trajectory import FlightConditions
from tolerance.specs.budget import budget_note
from tolerance.specs.campaign import SAMPLE_ID, CampaignSpec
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
    """Sample vehicles [start, stop), run the screen model on `threads` threads, write the chunk
    file and its record; a vehicle whose outcome is not finite stops the run (SpecError) with
    nothing written."""
    with numba_threads(threads):
        frame, sampling_s, physics_s = screen_frame(campaign, vehicle, start, stop, flight)
    t = time.perf_counter()
    store.write_chunk(frame, path, start, stop, digest)
    return {"vehicles": stop - start, "sampling_s": sampling_s, "physics_s": physics_s, "writing_s": time.perf_counter() - t}


# Truth runs go to the workers in pieces of this many, whatever --jobs: the same batches, the same
# results (a model with workers of its own takes them all at once).
TRUTH_PIECE = 128


def run_truth(model: RollModel, vehicle: VehicleConfig, columns: dict[str, np.ndarray], flight: FlightConditions | None,
              threads: int) -> pd.DataFrame:  # fmt: skip
    """The truth's outcomes of one piece on `threads` threads: `columns` the sample ids and
    perturbed fields."""
    fields = {f: values for f, values in columns.items() if f != SAMPLE_ID}
    with numba_threads(threads):
        return sample_outcomes(model, make_batch(vehicle, fields), flight, columns[SAMPLE_ID])


@contextmanager
def numba_threads(threads: int):
    """numba's kernels on `threads` threads inside the block (this thread's setting), on as many
    as before after it: a call made in the run's own process (tolerance.campaign.workers) leaves
    it its setting."""
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        yield
    finally:
        numba.set_num_threads(before)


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
    `nothing_to_do` True. Phases are shown on stderr when `progress` (default: a terminal).
    The campaign and vehicle are load_campaign's (checked against each other there, once)."""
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
        manifest = _first_manifest(campaign, vehicle, run_dir, digest)
        result = design_of(campaign).run(campaign, vehicle, run_dir, manifest,
                                         Execution(jobs, backend, scheduler, phases, started, compiled["compiled"]))  # fmt: skip
        store.write_parquet(result.rows, run_dir / store.LOCKIN)
        manifest.update(status="complete", **result.manifest)
        store.write_json(integrity.seal(manifest, run_dir), run_dir / store.MANIFEST)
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


def invocation(how: Execution, timings: dict[str, float], computed: int, model_s: float) -> dict:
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
