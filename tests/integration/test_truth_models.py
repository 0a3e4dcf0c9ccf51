"""Campaigns whose screen or truth is a simulation with workers of its own: an external command
(the worked example wrapping our analytical program reproduces `truth: analytical`,
with the real sample ids in its files; its failures stop the run with exit 2, name the samples
and leave nothing half-written, and --resume goes on from the screened samples) and JSBSim."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tolerance.campaign import runner, store
from tolerance.campaign import truth as truth_phase
from tolerance.cli import main
from tolerance.models import register, unregister
from tolerance.models.batch import make_batch
from tolerance.models.campaigns import load_campaign

from .test_campaign import assert_same_results, frames, run
from .test_external import FAKE, ROUNDING
from .test_truth import CHEAP

ROOT = Path(__file__).resolve().parents[2]
CAMPAIGN = ROOT / "examples" / "external-truth.yaml"
COPY = CHEAP.name  # the analytical program registered under another name


@pytest.fixture(scope="module")
def external_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("external-truth")
    return tmp / "run", run(CAMPAIGN, tmp / "run", jobs=2)


def test_external_truth_reproduces_the_analytical_program(external_run, tmp_path):
    """The example campaign's truth (64 runs through the protocol, 2 chunks at once) against the
    same campaign whose truth is the analytical program itself: every file the same, but for the
    model's name (classes and counts exactly; the figures the example observes from its
    histories to ROUNDING)."""
    close = ROUNDING["histories"]
    out, manifest = external_run
    register(CHEAP)
    try:
        copy = run(CAMPAIGN, tmp_path / "copy", [f"models.truth={COPY}"])
    finally:
        unregister(COPY)
    ours, theirs = frames(out), frames(tmp_path / "copy")
    truth = ours["truth.parquet"]
    assert len(truth) == 64 and truth["agree"].all()
    for column in truth_phase.COMPARED:  # the truth's figures are the screen's (the same program)
        pd.testing.assert_series_equal(truth[f"external_{column}"], truth[f"analytical_{column}"], check_names=False, **close)
    renamed = truth.rename(columns=lambda c: c.replace("external_", f"{COPY}_"))
    pd.testing.assert_frame_equal(renamed, theirs["truth.parquet"], **close)
    lockin = ours["lockin.parquet"].replace({"model": {"external": COPY}})
    pd.testing.assert_frame_equal(lockin, theirs["lockin.parquet"], check_exact=True)
    assert manifest["truth_lockin"] == {**copy["truth_lockin"], "model": "external"}
    assert manifest["truth_agreement"] == copy["truth_agreement"] == {"classes": 1.0, "lockin_confirmed": 1.0}


def test_external_screen_reproduces_the_analytical_screen(tmp_path):
    """`screen: external` (the example, returns: outcomes), chunks run from the campaign's own
    process: the samples file of a screen-only campaign is the analytical screen's."""
    common = ["samples=60", "models.truth=null"]
    run(CAMPAIGN, tmp_path / "external", [*common, "models.screen=external", "models.external.returns=outcomes",
                                          "models.external.chunk_size=30"], jobs=2)  # fmt: skip
    run(CAMPAIGN, tmp_path / "analytical", common)
    pd.testing.assert_frame_equal(frames(tmp_path / "external")["samples.parquet"],
                                  frames(tmp_path / "analytical")["samples.parquet"], check_exact=True)  # fmt: skip


def selected_ids(out: Path, overrides: list[str]) -> np.ndarray:
    """The sample ids of the truth runs, from the run's screened samples (sorted)."""
    campaign, _ = load_campaign(CAMPAIGN, overrides)
    samples = pd.read_parquet(out / "samples.parquet")
    return samples["sample_id"].to_numpy()[truth_phase.plan(samples, campaign).rows]


def assert_stopped_before_any_estimate(out: Path, err: str, failed: int) -> None:
    """One paragraph naming the failures and --resume; the run directory holds only what a
    --resume uses: the manifest (still running), the chunks and the screened samples (and the
    run's lock file)."""
    assert "Traceback" not in err and err.strip().count("\n") == 0
    assert f"failed for {failed} of 64 samples" in err and "no result was made from the rest" in err and "--resume" in err
    assert sorted(p.name for p in out.iterdir() if p.name != store.LOCK) == ["chunks", "manifest.json", "samples.parquet"]
    assert json.loads((out / "manifest.json").read_text())["status"] == "running"


@pytest.mark.parametrize("mode,extra,failed,why", [
    ("exit", [], 64, "status 3"),  # every chunk's command exits non-zero
    ("sleep", ["models.external.timeout_s=0.5"], 64, "timeout_s = 0.5"),
    ("nan", [], 2, "`p_rad_s` has NaN"),  # the first row of each chunk of 32
])  # fmt: skip
def test_a_failing_external_truth_stops_the_run(tmp_path, capsys, mode, extra, failed, why):
    (tmp_path / "fake.py").write_text(FAKE)
    overrides = [f"models.external.command=['{{python}}', fake.py, {mode}]", f"models.external.folder={tmp_path}", *extra]
    out = tmp_path / "run"
    assert main(["run", str(CAMPAIGN), "--out", str(out), *(a for o in overrides for a in ("--set", o))]) == 2
    _, err = capsys.readouterr()
    assert_stopped_before_any_estimate(out, err, failed)
    ids = selected_ids(out, overrides)
    named = ids[:5] if failed == 64 else ids[::32]  # the samples' real ids, in the files and the message
    for i in named:
        assert f"sample {i}: " in err
    assert why in err and ids.max() >= 64  # not the positions 0..63 of the truth runs


def test_resume_after_a_failed_truth_makes_only_the_truth_runs(external_run, tmp_path, capsys):
    """A wrapper that fails, then is fixed: --resume reuses the screened samples and ends with the
    files of a run that never failed."""
    wrapper = tmp_path / "wrapper.py"
    wrapper.write_text("import sys\nprint('licence server down', file=sys.stderr)\nsys.exit(4)\n")
    overrides = ["models.external.command=['{python}', wrapper.py, '{input}', '{output}']", f"models.external.folder={tmp_path}"]
    args = ["run", str(CAMPAIGN), "--out", str(tmp_path / "run"), *(a for o in overrides for a in ("--set", o))]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert_stopped_before_any_estimate(tmp_path / "run", err, 64)
    assert "licence server down" in err
    chunk = next((tmp_path / "run" / "chunks").iterdir())
    written = chunk.stat().st_mtime_ns
    example = ROOT / "examples" / "analytical_external.py"
    wrapper.write_text(f"import runpy\nrunpy.run_path({str(example)!r}, run_name='__main__')\n")
    assert main([*args, "--resume", "--keep-chunks"]) == 0
    assert chunk.stat().st_mtime_ns == written  # the screen was not run again
    assert_same_results(external_run[0], tmp_path / "run")


def test_jsbsim_truth_in_a_campaign(tmp_path, monkeypatch):
    """`truth: jsbsim` with --jobs 2: JSBSim gets all its runs at once in the campaign's own
    process (a call on a worker would not reach the patched function here), and they are
    JSBSim's outcomes of those samples."""
    pytest.importorskip("jsbsim", reason="JSBSim is not installed: pip install 'tolerance[jsbsim]'")
    from tolerance.models import jsbsim
    from tolerance.models.jsbsim import model as jsbsim_model

    calls, real = [], jsbsim_model.run
    monkeypatch.setattr(jsbsim_model, "run", lambda batch, *args: calls.append(batch.n) or real(batch, *args))
    monkeypatch.setattr(runner, "TRUTH_PIECE", 2)  # pieces that would go to both workers
    overrides = ["models.truth=jsbsim", "models.truth_samples=4"]
    manifest = run(CAMPAIGN, tmp_path / "run", overrides, jobs=2)
    assert calls == [4]
    truth = pd.read_parquet(tmp_path / "run" / "truth.parquet")
    assert manifest["truth_lockin"]["model"] == "jsbsim" and len(truth) == 4
    campaign, vehicle = load_campaign(CAMPAIGN, overrides)
    screened = pd.read_parquet(tmp_path / "run" / "samples.parquet").set_index("sample_id").loc[truth["sample_id"]]
    direct = jsbsim.MODEL.outcomes(make_batch(vehicle, {f: screened[f].to_numpy() for f in campaign.perturbed_fields}))
    for column in ("roll_class", "delta_p_max_q_rad_s", "max_load_factor_g", "lockin_margin"):
        assert np.array_equal(truth[f"jsbsim_{column}"].astype(str if column == "roll_class" else float),
                              direct[column].astype(str if column == "roll_class" else float))  # fmt: skip
