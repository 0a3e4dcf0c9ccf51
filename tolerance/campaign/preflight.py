"""What a run checks before any work (reads only, writes nothing: `run` and `run --dry-run`
share it), and its first model calls, where the kernels are compiled or loaded."""

from __future__ import annotations

import multiprocessing
import os
import sys
from pathlib import Path

from tolerance.campaign import integrity, store
from tolerance.campaign.designs import design_of
from tolerance.campaign.extremes import check_extremes, top_altitude_ft
from tolerance.campaign.phases import compiled_count
from tolerance.campaign.workers import end_with_parent
from tolerance.models import compiles_alone, get_model, own_workers
from tolerance.models.batch import make_batch, shared_flight
from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.limits import check_memory
from tolerance.specs.loading import SpecError
from tolerance.specs.vehicle import VehicleConfig

SHOWN_DIFFERENCES = 8  # fields named in a refused resume


def check_dir(run_dir: Path, campaign: CampaignSpec, vehicle: VehicleConfig, digest: str, resume: bool) -> dict | None:
    """Refuse a run directory this run must not use (reads only); the manifest of the run when
    it is complete and of this very config (integrity.checked_run: its files as its manifest
    records them; the run has nothing to do, with or without --resume), else None."""
    if run_dir.exists() and not run_dir.is_dir():
        raise SpecError(f"--out {run_dir} is a file, not a directory")
    if (run_dir / "chunks").exists() and not (run_dir / "chunks").is_dir():
        raise SpecError(f"{run_dir / 'chunks'} is not a directory: {run_dir} is damaged; choose another --out")
    if not (run_dir.exists() and store.holds_results(run_dir)):
        return None
    try:
        manifest = store.read_manifest(run_dir)
    except SpecError as exc:
        raise SpecError(f"--out {run_dir} exists, is not empty and is not a run of tolerance ({exc}): choose another --out") from None
    if manifest["config_hash"] != digest:
        differences = store.config_differences(manifest, campaign, vehicle)
        shown = "; ".join(differences[:SHOWN_DIFFERENCES]) + (f"; and {len(differences) - SHOWN_DIFFERENCES} more"
                                                             if len(differences) > SHOWN_DIFFERENCES else "")  # fmt: skip
        shown = shown if differences else f"hash {manifest['config_hash'][:12]}, this one {digest[:12]}"
        if not resume:
            raise SpecError(f"{run_dir} holds a run of another config ({shown}): choose another --out for this config "
                            f"(or delete {run_dir} to replace that run)")  # fmt: skip
        raise SpecError(
            f"refusing to resume {run_dir}: it was made from a different config ({shown}): resume it with the flags and "
            "--set it was started with (and the config files as they were), or choose another --out for this config"
        )
    try:
        return integrity.checked_run(run_dir).manifest
    except SpecError:
        pass  # not finished, or its files not as its manifest records them: resumed below
    if not resume:
        raise SpecError(f"{run_dir} holds an unfinished run of this config: add --resume to finish it, or choose another --out")
    if manifest.get("versions") != store.dependency_versions():
        raise SpecError(
            f"refusing to resume {run_dir}: it was made with other package versions "
            f"({manifest.get('versions')}); its chunks would not match new ones: start a new run"
        )
    return None


def preflight(campaign: CampaignSpec, vehicle: VehicleConfig, run_dir: Path, jobs: int, resume: bool) -> tuple[str, dict | None]:
    """Every check of a run that needs no model (reads only, writes nothing): (config hash, the
    manifest of the run in run_dir when --resume finds it complete, else None). The campaign
    and vehicle are checked against each other already, once, where they were built
    (tolerance.models.campaigns.check_against_vehicle)."""
    if jobs < 1:
        raise SpecError(f"--jobs must be at least 1, got {jobs}")
    digest = store.config_hash(campaign, vehicle)
    if run_dir.is_dir():
        store.refuse_if_locked(run_dir)
    finished = check_dir(run_dir, campaign, vehicle, digest, resume)
    if finished is None:
        _warn_on_costs(campaign)
        check_memory(campaign, vehicle, jobs, top_altitude_ft=top_altitude_ft(campaign, vehicle))
    return digest, finished


def warm_up(campaign: CampaignSpec, vehicle: VehicleConfig) -> None:
    """The first calls of the models the run calls, where their kernels are compiled or loaded
    (before any worker starts, so that the workers find them in the numba cache): the screen on
    the tolerances' extremes (check_extremes), then the nominal vehicle on the other model this
    run calls in the campaign's numba processes (its truth, or importance sampling's model).

    A model that compiles its kernels without a trajectory (registry.compiles_alone: the 6-DOF)
    compiles them meanwhile in a second process, on the other core; when the screen's call here
    found every kernel in the cache, so will that model's, and the second process is stopped."""
    other = _other_model(campaign)
    helper = start_compile(other, vehicle) if other is not None and compiles_alone(other) else None
    try:
        before = compiled_count()
        check_extremes(campaign, vehicle)
        if helper is not None and compiled_count() > before:  # a cold cache: let it finish
            helper.join()
        if other is not None:
            other.outcomes(make_batch(vehicle), shared_flight(vehicle, campaign.perturbed_fields))
    finally:
        if helper is not None:  # stopped, if still running (a warm cache, or a call here failed)
            helper.terminate()
            helper.join()


def _other_model(campaign: CampaignSpec):
    """The model besides the screen that the run calls in its numba processes, or None."""
    design = design_of(campaign)
    name = design.truth_model(campaign) or design.sampled_model(campaign)
    if name is None or name == campaign.models.screen:
        return None
    model = get_model(name, campaign.models.external)
    return None if own_workers(model) else model


def start_compile(model, vehicle: VehicleConfig) -> multiprocessing.Process:
    """The second process of warm_up, started: it ends with this one (workers.end_with_parent)."""
    helper = multiprocessing.get_context("spawn").Process(target=_compile, args=(model, vehicle),
                                                          name="tolerance-compile", daemon=True)  # fmt: skip
    helper.start()
    return helper


def _compile(model, vehicle: VehicleConfig) -> None:
    """In the second process of warm_up: the model's kernels, into the numba cache (what goes
    wrong here goes wrong again, and is said, in the run's own call)."""
    end_with_parent()
    sys.stdout = sys.stderr = open(os.devnull, "w")
    try:
        model.compile_kernels(vehicle)
    except Exception:  # noqa: BLE001 - raised again, with its message, by the run's own call
        pass


def _warn_on_costs(campaign: CampaignSpec) -> None:
    """A truth model cheaper than the screen is allowed (the estimate stays unbiased), but said."""
    model, external = design_of(campaign).truth_model(campaign), campaign.models.external
    if model is not None and get_model(model, external).cost < get_model(campaign.models.screen, external).cost:
        print(f"tolerance run: note: the truth model {model!r} is cheaper than the screen {campaign.models.screen!r}: "
              "a screen-only campaign with the truth as its screen would cost less", file=sys.stderr)  # fmt: skip
