"""The run pipeline as a user meets it: `run --dry-run` (the plan, nothing written, an estimate
that scales with the work and lands near a real run), the phases and their durations, the
figures of this invocation only, a resume refused naming the fields that differ, a complete
run left alone by --resume, and chunks/ removed once the run is complete."""

import itertools
import json
import math
import signal
import sys
import types

import numba
import pandas as pd
import pytest

from tolerance.campaign import plan as plan_module
from tolerance.campaign import monte_carlo_run, runner, store
from tolerance.campaign.phases import Phases, kernels
from tolerance.cli import main
from tolerance.models.campaigns import load_campaign
from tolerance.specs.campaign import SEED_BLOCK
from tolerance.specs.limits import memory_estimate

from .test_campaign import assert_same_results, run, write_campaign

TRUTH = {"models": {"screen": "analytical", "truth": "sixdof", "truth_samples": 8}}


def dry_run(capsys, path, *argv):
    code = main(["run", str(path), "--dry-run", "--json", *argv])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return json.loads(captured.out)


def files(run_dir):
    """{relative path: mtime_ns} of every file and folder under run_dir."""
    return {str(p.relative_to(run_dir)): p.stat().st_mtime_ns for p in sorted(run_dir.rglob("*"))}


def test_dry_run_prints_the_plan_and_writes_nothing(tmp_path, capsys):
    path = write_campaign(tmp_path, samples=4 * SEED_BLOCK, **TRUTH)
    out = tmp_path / "never"
    plan = dry_run(capsys, path, "--out", str(out), "--jobs", "2")
    assert not out.exists()
    assert plan["samples"] == 4 * SEED_BLOCK and plan["chunks"] == 4 and plan["chunk_size"] == SEED_BLOCK
    assert (plan["screen"], plan["truth"], plan["truth_runs"], plan["jobs"]) == ("analytical", "sixdof", 8, 2)
    for key in ("samples", "chunks", "chunk_size", "truth_runs", "jobs", "chunks_done", "kernels_compiled"):
        assert type(plan[key]) is int, key
    assert plan["out"] == str(out) and plan["backend"] == "loky" and plan["nothing_to_do"] is False
    assert set(plan["estimated_s"]) >= {"sampling+physics", "aggregation", "truth runs"}
    assert plan["estimated_seconds"] == pytest.approx(sum(plan["estimated_s"].values())) and plan["estimated_seconds"] > 0
    campaign, vehicle = load_campaign(path)
    assert plan["estimated_peak_mb"] == pytest.approx(memory_estimate(campaign, vehicle, 2)["peak"] / 2**20)
    assert main(["run", str(path), "--out", str(out), "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert "nothing written" in text and "4 chunks" in text and "estimated time" in text and "MB" in text
    assert not out.exists()


def test_dry_run_estimate_scales_with_the_work(tmp_path, capsys, monkeypatch):
    """With the calibration fixed at 0.5 s a call and 1 ms a vehicle, each phase's estimate is
    its calls and vehicles at those costs (plus the shared trajectory, timed once)."""
    monkeypatch.setattr(plan_module, "_linear_cost", lambda seconds, n: (0.5, 1e-3))
    chunks, truth = 6, 300
    path = write_campaign(tmp_path, samples=chunks * SEED_BLOCK, models={**TRUTH["models"], "truth_samples": truth})
    s = dry_run(capsys, path, "--out", str(tmp_path / "never"))["estimated_s"]
    assert s["sampling+physics"] == pytest.approx(chunks * 0.5 + chunks * SEED_BLOCK * 1e-3, abs=0.2)
    assert s["aggregation"] == pytest.approx(0.5 + chunks * SEED_BLOCK * 1e-3)
    assert s["truth runs"] == pytest.approx(math.ceil(truth / runner.TRUTH_PIECE) * 0.5 + truth * 1e-3)


def test_dry_run_estimate_is_near_a_real_run(tmp_path, capsys):
    """Within a factor 3 of the run's time (kernels aside), measured back to back on this
    machine as loaded: the linear screen on 12 chunks and 64 6-DOF truth runs."""
    path = write_campaign(tmp_path, samples=12 * SEED_BLOCK, models={"screen": "linear", "truth": "sixdof", "truth_samples": 64})
    plan = dry_run(capsys, path, "--out", str(tmp_path / "run"))
    t = run(path, tmp_path / "run")["timings_s"]
    estimated = plan["estimated_seconds"] - plan["estimated_s"].get("kernels", 0.0)
    assert 1 / 3 < estimated / (t["total_s"] - t["compile_s"]) < 3, (plan["estimated_s"], t)


def test_dry_run_refuses_what_the_run_refuses_and_sees_a_resume(tmp_path, capsys):
    path = write_campaign(tmp_path, samples=2 * SEED_BLOCK)
    out = tmp_path / "run"
    run(path, out, keep_chunks=True)
    assert main(["run", str(path), "--out", str(out), "--dry-run", "--seed", "8"]) == 2  # another config
    assert "holds a run of another config" in capsys.readouterr().err
    assert main(["run", str(path), "--out", str(tmp_path / "never"), "--dry-run", "--jobs", "0"]) == 2
    assert main(["run", str(path), "--out", str(tmp_path / "never"), "--dry-run", "--backend", "dask"]) == 2
    assert "--scheduler" in capsys.readouterr().err and not (tmp_path / "never").exists()
    for resume in ([], ["--resume"]):  # complete, same config: nothing to do, said so
        assert dry_run(capsys, path, "--out", str(out), *resume)["nothing_to_do"] is True
    manifest = json.loads((out / store.MANIFEST).read_text())
    (out / store.MANIFEST).write_text(json.dumps({**manifest, "status": "running"}))
    store.discard_chunk(store.chunk_path(out, 1))
    before = files(out)
    assert main(["run", str(path), "--out", str(out), "--dry-run"]) == 2  # unfinished, no --resume
    assert "add --resume to finish it" in capsys.readouterr().err
    plan = dry_run(capsys, path, "--out", str(out), "--resume")
    assert (plan["chunks"], plan["chunks_done"], plan["nothing_to_do"]) == (2, 1, False)
    assert files(out) == before


def test_importance_dry_run(tmp_path, capsys):
    path = write_campaign(tmp_path, method="importance", importance={"runs_per_level": 512, "max_levels": 2, "final_runs": 8192})
    plan = dry_run(capsys, path, "--out", str(tmp_path / "never"))
    assert plan["chunks"] == 0 and plan["sampled_model"] == "analytical" and plan["estimated_seconds"] > 0
    assert not (tmp_path / "never").exists()


def test_a_run_shows_its_phases_on_a_terminal_and_its_own_figures(tmp_path, capsys):
    path = write_campaign(tmp_path, samples=3 * SEED_BLOCK, **TRUTH)
    manifest = runner.run_campaign(*load_campaign(path), tmp_path / "run", progress=True)
    err = capsys.readouterr().err
    for line in ("kernels: ", "sampling+physics: ", "(12,288 vehicles in 3 chunks)", "aggregation...", "aggregation: ",
                 "truth runs (8 of sixdof)...", "truth runs (8 of sixdof): "):  # fmt: skip
        assert line in err, line
    t = manifest["timings_s"]
    assert set(t) == {"compile_s", "sampling_s", "physics_s", "writing_s", "chunks_wall_s", "aggregate_s", "truth_s", "total_s"}
    assert t["total_s"] >= t["compile_s"] + t["chunks_wall_s"] + t["aggregate_s"] + t["truth_s"]
    assert manifest["vehicles_computed"] == 3 * SEED_BLOCK and manifest["chunks_computed"] == 3 and manifest["chunks_reused"] == 0
    assert manifest["vehicles_per_s"] == pytest.approx(3 * SEED_BLOCK / t["chunks_wall_s"])
    run(path, tmp_path / "quiet")  # progress=False
    assert "sampling+physics" not in capsys.readouterr().err


def test_the_first_compilation_is_announced_and_counted(capsys, monkeypatch):
    """A kernel compiled inside the phase (not in any cache): announced once when its compilation
    starts, and counted."""
    module = types.ModuleType("tolerance._fresh_kernel")
    module.twice = numba.njit(lambda x: 2 * x)
    monkeypatch.setitem(sys.modules, module.__name__, module)
    phases = Phases("c", show=True)
    with kernels(phases) as compiled:
        module.twice(1.0)
        module.twice(2.0)  # compiled once
    err = capsys.readouterr().err
    assert err.count("compiling numba kernels") == 1 and compiled["compiled"] == 1 and "(1 compiled)" in err
    with kernels(phases) as compiled:
        module.twice(3.0)
    assert "compiling" not in capsys.readouterr().err and compiled["compiled"] == 0


def test_a_resume_counts_only_what_it_computed(tmp_path, monkeypatch):
    """A run stopped in its aggregation keeps its chunks; the resume computes none of them,
    says so in its figures, and ends with the files of a run never stopped."""
    path = write_campaign(tmp_path, samples=3 * SEED_BLOCK, **TRUTH)
    out = tmp_path / "run"

    def stop(*_):
        raise KeyboardInterrupt

    with monkeypatch.context() as patch:
        patch.setattr(monte_carlo_run, "probability_tables", stop)
        with pytest.raises(KeyboardInterrupt):
            run(path, out)
    assert len(list((out / "chunks").glob("*.arrow"))) == 3
    assert json.loads((out / store.MANIFEST).read_text())["status"] == "running"
    manifest = run(path, out, resume=True)
    assert (manifest["vehicles_computed"], manifest["chunks_computed"], manifest["chunks_reused"]) == (0, 0, 3)
    assert manifest["vehicles_per_s"] is None and not (out / "chunks").exists()
    run(path, tmp_path / "unbroken")
    assert_same_results(out, tmp_path / "unbroken")


def test_a_complete_run_of_the_same_config_does_nothing_and_prints_its_answer(tmp_path, capsys, monkeypatch):
    path = write_campaign(tmp_path, samples=SEED_BLOCK, **TRUTH)
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out)]) == 0
    before = files(out)
    answer = capsys.readouterr().out
    for module, name in ((runner, "warm_up"), (monte_carlo_run, "run"), (monte_carlo_run, "probability_tables"), (monte_carlo_run, "_truth_check")):
        monkeypatch.setattr(module, name, lambda *a, **k: pytest.fail("a complete run was worked on"))
    for resume in (["--resume"], []):  # the README's first command run again, as it is
        assert main(["run", str(path), "--out", str(out), *resume]) == 0
        text = capsys.readouterr().out
        assert "already complete: nothing to do; the report and the gate read it as it is" in text
        assert "P(persistent lock-in)" in text and "vehicles/s" not in text  # the answer, no figures of work not done
        assert [line for line in text.splitlines() if "P(persistent" in line] == [
            line for line in answer.splitlines() if "P(persistent" in line]
        assert files(out) == before


def test_a_refused_resume_names_the_fields_that_differ(tmp_path, capsys):
    path = write_campaign(tmp_path, samples=SEED_BLOCK)
    out = tmp_path / "run"
    run(path, out)
    before = files(out)
    assert main(["run", str(path), "--out", str(out), "--resume", "--samples", str(2 * SEED_BLOCK), "--set",
                 "tolerances.asymmetry.cn0.std=0.0003"]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert f"samples: {SEED_BLOCK} then, {2 * SEED_BLOCK} now" in err
    assert "tolerances.asymmetry.cn0.std: 0.0002 then, 0.0003 now" in err
    assert "flags and --set it was started with" in err and "another --out" in err and err.count("\n") == 1
    assert files(out) == before


def test_differences_of_the_resolved_vehicle_and_of_old_manifests(tmp_path):
    path = write_campaign(tmp_path)
    campaign, vehicle = load_campaign(path)
    other, moved = load_campaign(path, ["set={asymmetry.cn0: 0.0001}"])
    manifest = {"campaign_spec": other.model_dump(mode="json"), "vehicle_spec": moved.model_dump(mode="json")}
    assert store.config_differences(manifest, campaign, vehicle) == [
        "set.asymmetry.cn0: 0.0001 then, 0.0 now", "vehicle's asymmetry.cn0: 0.0001 then, 0.0 now"]  # fmt: skip
    assert store.config_differences({}, campaign, vehicle) == []  # a manifest without them: the hashes are named


def test_chunks_are_removed_once_complete_unless_kept(tmp_path, capsys):
    path = write_campaign(tmp_path, samples=2 * SEED_BLOCK)
    assert main(["run", str(path), "--out", str(tmp_path / "run")]) == 0
    assert not (tmp_path / "run" / "chunks").exists()
    store.complete_run(tmp_path / "run")
    assert main(["gate", str(tmp_path / "run")]) in (0, 1)
    assert main(["run", str(path), "--out", str(tmp_path / "kept"), "--keep-chunks"]) == 0
    assert len(list((tmp_path / "kept" / "chunks").glob("*.arrow"))) == 2
    assert_same_results(tmp_path / "run", tmp_path / "kept")


def test_a_stop_while_chunks_are_removed_leaves_a_complete_run(tmp_path, capsys, monkeypatch):
    path = write_campaign(tmp_path, samples=2 * SEED_BLOCK)
    out = tmp_path / "run"

    def half_then_killed(run_dir):
        store.discard_chunk(store.chunk_path(run_dir, 0))
        raise KeyboardInterrupt

    with monkeypatch.context() as patch:
        patch.setattr(store, "remove_chunks", half_then_killed)
        with pytest.raises(KeyboardInterrupt):
            run(path, out)
    assert store.complete_run(out)["status"] == "complete" and (out / "chunks").is_dir()
    assert main(["gate", str(out)]) in (0, 1)
    assert main(["run", str(path), "--out", str(out), "--resume"]) == 0
    assert "already complete" in capsys.readouterr().out
    def refused(run_dir):
        raise PermissionError(13, "Permission denied")

    with monkeypatch.context() as patch:
        patch.setattr(store, "remove_chunks", refused)
        run(path, tmp_path / "locked")
    assert "could not be removed (Permission denied)" in capsys.readouterr().err
    store.complete_run(tmp_path / "locked")


def test_manifest_timings_keep_their_readers(tmp_path, capsys):
    """The CLI's summary reads the manifest's figures; text and JSON agree."""
    path = write_campaign(tmp_path, samples=SEED_BLOCK)
    assert main(["run", str(path), "--out", str(tmp_path / "run"), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert type(payload["vehicles_computed"]) is int and payload["timings_s"]["total_s"] > 0
    assert pd.read_parquet(tmp_path / "run" / store.SAMPLES).shape[0] == SEED_BLOCK


@pytest.mark.parametrize("config, shared", [("baseline-tolerances.yaml", True), ("full-tolerances.yaml", False)])
def test_the_warm_up_calls_the_screen_as_the_chunks_do(monkeypatch, config, shared):
    """With the campaign's shared flight conditions, or without when its vehicles fly their own
    trajectories: the same kernel path, so that the warm-up compiles what the chunks run (a
    warm-up down the other path left every worker to compile the chunks' kernels itself)."""
    from tolerance.campaign import extremes
    from tolerance.models import get_model
    from tolerance.models.batch import shared_flight

    from ..conftest import CONFIGS

    campaign, vehicle = load_campaign(CONFIGS / config, [f"samples={SEED_BLOCK}"])
    real, given = get_model(campaign.models.screen), []

    class Recording:
        def __getattr__(self, name):
            return getattr(real, name)

        def outcomes(self, batch, flight=None):
            given.append(flight is not None)
            return real.outcomes(batch, flight)

    for module in (extremes, runner):
        monkeypatch.setattr(module, "get_model", lambda *args: Recording())
    extremes.check_extremes(campaign, vehicle)
    runner.screen_frame(campaign, vehicle, 0, 256, shared_flight(vehicle, campaign.perturbed_fields))
    assert given == [shared, shared]


@pytest.mark.parametrize("cold", [True, False])
def test_a_cold_warm_up_compiles_the_truth_in_a_second_process(tmp_path, monkeypatch, cold):
    """The 6-DOF truth's kernels compile in a second process while the screen's call compiles
    the screen's: on a cold numba cache it runs to its end (exit 0) before the warm-up ends; on
    a warm one it is stopped (the truth's call here loads them). A screen that fails stops it."""
    from tolerance.campaign import preflight
    from tolerance.specs.loading import SpecError

    campaign, vehicle = load_campaign(write_campaign(tmp_path, samples=SEED_BLOCK, **TRUTH))
    counts = itertools.count()  # a kernel compiled between any two looks
    monkeypatch.setattr(preflight, "compiled_count", (lambda: next(counts)) if cold else (lambda: 0))
    started = []

    def start(*args):
        started.append(real_start(*args))
        return started[-1]

    real_start = preflight.start_compile
    monkeypatch.setattr(preflight, "start_compile", start)
    preflight.warm_up(campaign, vehicle)
    assert len(started) == 1 and not started[0].is_alive()
    assert started[0].exitcode == (0 if cold else -signal.SIGTERM)
    broken = campaign.model_copy(update={"tolerances": {**campaign.tolerances, "asymmetry.cn0": campaign.tolerances[
        "asymmetry.cn0"].model_copy(update={"std": 1e300})}})  # fmt: skip
    with pytest.raises(SpecError, match="asymmetry.cn0"):
        preflight.warm_up(broken, vehicle)
    assert len(started) == 2 and not started[1].is_alive()
