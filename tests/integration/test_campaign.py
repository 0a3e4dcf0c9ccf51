"""Campaigns end to end: reproducibility, resume after a kill, refusals, the gate, Dask, and
the estimator against probabilities integrated from independently found class boundaries."""

import json
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy.stats import norm

from tolerance.models import analytical
from tolerance.models.batch import make_batch
from tolerance.campaign.runner import run_campaign
from tolerance.cli import main
from tolerance.models import evaluator
from tolerance.models.campaigns import load_campaign
from tolerance.specs.campaign import SEED_BLOCK
from tolerance.specs.loading import SpecError

from ..conftest import REFERENCE

BASE = {
    "name": "test-campaign",
    "vehicle": str(REFERENCE),
    "set": {"asymmetry.cn0": 0.0},
    "samples": 3 * SEED_BLOCK,
    "seed": 7,
    "chunk_size": SEED_BLOCK,
    "tolerances": {
        "asymmetry.cn0": {"dist": "normal", "mean": 0.0002, "std": 0.0002},
        "asymmetry.cm0": {"dist": "normal", "mean": 0.0, "std": 0.0001},
        "asymmetry.cg_offset": {"dist": "polar", "radius": {"dist": "rayleigh", "scale": 0.0015}},
        "entry.roll_rate_rad_s": {"dist": "truncnormal", "mean": 12.56, "std": 1.0, "low": 8.0, "high": 18.0},
    },
    "limits": {"max_load_factor_g": 10.0},
    "tables": [{"by": "asymmetry.cn0", "bins": 6}, {"by": ["asymmetry.cn0", "asymmetry.cm0"], "bins": 3}],
    "gate": {"max_lockin_probability": 0.5, "confidence": 0.95},
    "models": {"screen": "analytical", "truth": None},  # the fastest screen, stated (the default is linear)
}


def write_campaign(tmp_path, name="campaign.yaml", **changes):
    spec = {**BASE, **changes}
    path = tmp_path / name
    path.write_text(yaml.safe_dump(spec))
    return path


def run(path, out, overrides=(), **kwargs):
    campaign, vehicle = load_campaign(path, list(overrides))
    return run_campaign(campaign, vehicle, out, progress=False, **kwargs)


def frames(out):
    names = ("samples.parquet", "lockin.parquet", "truth.parquet")
    return {name: pd.read_parquet(out / name) for name in names if (out / name).exists()}


def assert_same_results(a, b):
    assert frames(a).keys() == frames(b).keys()
    for name, frame in frames(a).items():
        pd.testing.assert_frame_equal(frame, frames(b)[name], check_exact=True, obj=name)


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("reference")
    path = write_campaign(tmp)
    run(path, tmp / "run")
    return path, tmp / "run"


def test_outputs_and_columns(reference_run):
    _, out = reference_run
    samples = pd.read_parquet(out / "samples.parquet")
    assert len(samples) == BASE["samples"] and samples["sample_id"].tolist() == list(range(BASE["samples"]))
    for column in ("asymmetry.cn0", "asymmetry.cm0", "asymmetry.cg_offset_y_ft", "asymmetry.cg_offset_z_ft",
                   "entry.roll_rate_rad_s", "roll_class", "locked_in", "delta_p_max_q_rad_s", "max_load_factor_g",
                   "lockin_margin"):  # fmt: skip
        assert column in samples.columns
    tables = pd.read_parquet(out / "lockin.parquet")
    assert {"table", "n", "n_lockin", "p_lockin", "ci_low", "ci_high"} <= set(tables.columns)
    overall = tables[tables["table"] == "overall"].iloc[0]
    assert overall["n_lockin"] == samples["locked_in"].sum()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete" and manifest["seed"] == 7 and len(manifest["config_hash"]) == 64
    assert set(manifest["timings_s"]) >= {"sampling_s", "physics_s", "writing_s", "truth_s", "total_s"}


def test_same_files_whatever_jobs_and_chunking(reference_run, tmp_path):
    path, out = reference_run
    run(path, tmp_path / "two-jobs", jobs=2)
    assert_same_results(out, tmp_path / "two-jobs")
    rechunked = write_campaign(tmp_path, chunk_size=2 * SEED_BLOCK)
    run(rechunked, tmp_path / "big-chunks")
    assert_same_results(out, tmp_path / "big-chunks")


def test_resume_after_a_kill_gives_the_same_files(tmp_path):
    path = write_campaign(tmp_path, samples=8 * SEED_BLOCK)
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "tolerance.cli", "run", str(path), "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None and not list((out / "chunks").glob("*.arrow")):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    run(path, out, resume=True)
    run(path, tmp_path / "unbroken")
    assert_same_results(out, tmp_path / "unbroken")


def test_refusals(reference_run, tmp_path, capsys):
    path, out = reference_run
    before = (out / "manifest.json").read_text()
    assert main(["run", str(path), "--out", str(out), "--resume", "--seed", "8"]) == 2  # another config
    assert "different config" in capsys.readouterr().err
    assert main(["run", str(path), "--out", str(out), "--seed", "8"]) == 2  # another config, without --resume
    err = capsys.readouterr().err
    assert "holds a run of another config" in err and "seed: " in err and "choose another --out" in err
    assert (out / "manifest.json").read_text() == before  # nothing lost
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    assert main(["run", str(path), "--out", str(foreign), "--resume"]) == 2
    assert (foreign / "notes.txt").read_text() == "mine" and len(list(foreign.iterdir())) == 1


def test_bad_campaign_writes_nothing(tmp_path, capsys):
    bad = write_campaign(tmp_path, tolerances={"asymmetry.cn0": {"dist": "gaussian", "std": 1.0}})
    assert main(["run", str(bad), "--out", str(tmp_path / "never")]) == 2
    assert "asymmetry.cn0" in capsys.readouterr().err
    assert not (tmp_path / "never").exists()
    assert main(["run", str(write_campaign(tmp_path, "c2.yaml")), "--out", str(tmp_path / "never"), "--samples", "0"]) == 2
    assert not (tmp_path / "never").exists()


def test_gate(reference_run, tmp_path, capsys):
    _, out = reference_run
    p = pd.read_parquet(out / "samples.parquet")["locked_in"].mean()
    junit = tmp_path / "gate.xml"
    assert main(["gate", str(out), "--max-probability", str(min(0.99, 2 * p)), "--junit", str(junit)]) == 0
    assert capsys.readouterr().out.startswith("PASS")
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite.get("failures") == "0"
    assert main(["gate", str(out), "--max-probability", str(p / 2), "--junit", str(junit)]) == 1
    assert capsys.readouterr().out.startswith("FAIL")
    assert ET.parse(junit).getroot().find("testsuite/testcase/failure") is not None
    assert main(["gate", str(out), "--max-probability", "2"]) == 2


def test_gate_refuses_unusable_run_directories(reference_run, tmp_path, capsys):
    assert main(["gate", str(tmp_path / "missing")]) == 2
    corrupt = tmp_path / "corrupt"
    corrupt.mkdir()
    (corrupt / "manifest.json").write_text("{not json")
    assert main(["gate", str(corrupt)]) == 2
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "manifest.json").write_text(json.dumps({"name": "other tool"}))
    assert main(["gate", str(foreign)]) == 2
    _, out = reference_run
    partial = tmp_path / "partial"
    partial.mkdir()
    manifest = json.loads((out / "manifest.json").read_text())
    (partial / "manifest.json").write_text(json.dumps({**manifest, "status": "running"}))
    assert main(["gate", str(partial)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("error:") == 4


def test_dask_backend_gives_the_same_files(reference_run, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    path, out = reference_run
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        run(path, tmp_path / "dask", backend="dask", scheduler=cluster.scheduler_address)
    assert_same_results(out, tmp_path / "dask")


def test_dask_backend_needs_a_reachable_scheduler(reference_run, tmp_path):
    path, _ = reference_run
    with pytest.raises(SpecError, match="scheduler"):
        run(path, tmp_path / "nowhere", backend="dask")


def _boundary(reference, lo, hi, is_upper_class, tol=1e-8):
    """Bisection on C_n0 for the switch of a class predicate (false at lo, true at hi)."""
    evaluate = evaluator("analytical", reference)

    def pred(x):
        table = evaluate(make_batch(reference, {"asymmetry.cn0": [x]}))
        return is_upper_class(str(table["roll_class"].iloc[0]))

    assert not pred(lo) and pred(hi)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if pred(mid) else (mid, hi)
    return 0.5 * (lo + hi)


def test_estimator_matches_probability_integrated_from_class_boundaries(reference, tmp_path):
    """C_m0 = 0, fixed c.g. offset and roll rate, C_n0 ~ normal: lock-in happens exactly for
    C_n0 between the lock-in and supercritical boundaries, so P = Phi(b) - Phi(a)."""
    mean, std = 0.00045, 0.00025
    lower = _boundary(reference, 0.0, 0.0004, lambda c: c in ("persistent_lockin", "supercritical"))
    upper = _boundary(reference, 0.0004, 0.01, lambda c: c == "supercritical")
    # the lock-in set along C_n0 is that one interval: a scan finds no lock-in outside it
    scan = np.linspace(mean - 5 * std, mean + 5 * std, 801)
    table = analytical.outcomes(make_batch(reference, {"asymmetry.cn0": scan}))
    locked = table["locked_in"].to_numpy()
    inside = (scan > lower) & (scan < upper)
    assert np.array_equal(locked[~np.isclose(scan, lower, rtol=1e-3) & ~np.isclose(scan, upper, rtol=1e-3)],
                          inside[~np.isclose(scan, lower, rtol=1e-3) & ~np.isclose(scan, upper, rtol=1e-3)])  # fmt: skip
    expected = norm.cdf(upper, mean, std) - norm.cdf(lower, mean, std)

    path = write_campaign(tmp_path, samples=5 * SEED_BLOCK, chunk_size=5 * SEED_BLOCK, tables=[], limits={},
                          set={"asymmetry.cn0": 0.0, "asymmetry.cm0": 0.0},
                          tolerances={"asymmetry.cn0": {"dist": "normal", "mean": mean, "std": std}},
                          gate={"max_lockin_probability": 0.5, "confidence": 0.999})  # fmt: skip
    run(path, tmp_path / "run")
    overall = pd.read_parquet(tmp_path / "run" / "lockin.parquet").query("table == 'overall'").iloc[0]
    assert overall["ci_low"] <= expected <= overall["ci_high"]
    assert abs(overall["p_lockin"] - expected) < 0.02




@pytest.mark.parametrize("name", ["baseline-tolerances.yaml", "tight-tolerances.yaml"])
def test_shipped_campaigns_run(name, tmp_path):
    from ..conftest import CONFIGS

    manifest = run(CONFIGS / name, tmp_path / "run", [f"samples={SEED_BLOCK}", "models.truth_samples=4"])
    assert manifest["status"] == "complete" and manifest["samples"] == SEED_BLOCK


def test_limits_are_outcome_figures(reference, tmp_path, capsys):
    from tolerance.specs.campaign import LIMITABLE

    table = analytical.outcomes(make_batch(reference))
    assert all(np.issubdtype(table[name].dtype, np.floating) for name in LIMITABLE)
    for bad in ("{nosuch: 3}", "{roll_class: 1}"):
        assert main(["run", str(write_campaign(tmp_path)), "--out", str(tmp_path / "never"), "--set", f"limits={bad}"]) == 2
        assert "limits" in capsys.readouterr().err
    assert not (tmp_path / "never").exists()


def test_out_that_is_a_file(tmp_path, capsys):
    target = tmp_path / "a-file"
    target.write_text("keep")
    assert main(["run", str(write_campaign(tmp_path)), "--out", str(target)]) == 2
    assert "not a directory" in capsys.readouterr().err and target.read_text() == "keep"


def test_resume_refuses_other_package_versions_and_sweeps_temporaries(tmp_path, capsys):
    path = write_campaign(tmp_path, samples=SEED_BLOCK)
    out = tmp_path / "run"
    out.mkdir()
    (out / ".manifest.json.4242.tmp").write_text("{half")  # killed while writing the first manifest
    run(path, out, resume=True)
    assert not list(out.glob(".*.tmp"))
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["versions"]["numba"] = "0.0.1"
    manifest["status"] = "running"  # interrupted (a complete run is left as it is, whatever made it)
    (out / "manifest.json").write_text(json.dumps(manifest))
    assert main(["run", str(path), "--out", str(out), "--resume"]) == 2
    assert "other package versions" in capsys.readouterr().err
