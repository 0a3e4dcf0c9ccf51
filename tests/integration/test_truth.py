"""Multi-fidelity campaigns end to end: the truth runs, their tables, the estimate recomputed
from them, independence from --jobs, screen-only and brute-force campaigns, and bad input."""

import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from tolerance.campaign import multifidelity as mf
from tolerance.cli import main
from tolerance.models import analytical, get_model, register, unregister
from tolerance.models.batch import make_batch
from tolerance.models.campaigns import load_campaign
from tolerance.specs.campaign import SEED_BLOCK

from .test_campaign import assert_same_results, run, write_campaign

TRUTH = {"screen": "analytical", "truth": "sixdof", "truth_samples": 40}


@pytest.fixture(scope="module")
def truth_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("truth")
    path = write_campaign(tmp, samples=SEED_BLOCK, models=TRUTH)
    manifest = run(path, tmp / "run")
    return path, tmp / "run", manifest


def test_truth_runs_and_their_tables(truth_run):
    path, out, manifest = truth_run
    samples = pd.read_parquet(out / "samples.parquet")
    truth = pd.read_parquet(out / "truth.parquet")
    assert len(truth) == 40 and truth["sample_id"].is_unique and truth["weight"].sum() == pytest.approx(len(samples))
    screened = samples.set_index("sample_id").loc[truth["sample_id"]]
    assert np.array_equal(truth["analytical_delta_p_max_q_rad_s"], screened["delta_p_max_q_rad_s"])
    # the truth's figures are the 6-DOF's own on those samples
    campaign, vehicle = load_campaign(path)
    batch = make_batch(vehicle, {f: screened[f].to_numpy() for f in campaign.perturbed_fields})
    direct = get_model("sixdof").outcomes(batch)
    assert np.array_equal(truth["sixdof_roll_class"].astype(str), direct["roll_class"].astype(str))
    assert np.array_equal(truth["agree"], truth["analytical_roll_class"].astype(str) == truth["sixdof_roll_class"].astype(str))

    tables = pd.read_parquet(out / "lockin.parquet")
    assert set(tables["model"]) == {"analytical", "sixdof"}
    strata = tables[tables["table"] == "strata"]
    assert strata["truth_runs"].sum() == 40 and strata["n"].sum() == len(samples) and strata["weight"].sum() == pytest.approx(1)
    screen_overall = tables[(tables["table"] == "overall") & (tables["model"] == "analytical")].iloc[0]
    assert strata["screen_n_lockin"].sum() == screen_overall["n_lockin"]
    # the estimate from truth.parquet alone: sum over strata of W_h k_h / n_h
    by_stratum = truth.assign(locked=truth["sixdof_roll_class"] == "persistent_lockin").groupby("stratum")
    expected = (strata.set_index("bin")["weight"] * by_stratum["locked"].mean()).sum()
    overall = tables[(tables["table"] == "overall") & (tables["model"] == "sixdof")].iloc[0]
    assert overall["p_lockin"] == pytest.approx(expected) and overall["method"] == mf.METHOD
    assert overall["truth_runs"] == 40 and overall["ci_low"] <= overall["p_lockin"] <= overall["ci_high"]
    for name in ("max_load_factor_g", "class_transient", "class_no_resonance"):
        assert overall["ci_low" + f"_{name}"] <= overall[f"p_{name}"] <= overall["ci_high" + f"_{name}"]

    summary = manifest["truth_lockin"]
    assert summary["model"] == "sixdof" and summary["runs"] == 40 and summary["p_lockin"] == overall["p_lockin"]
    assert set(summary) >= {"model", "runs", "p_lockin", "ci_low", "ci_high", "confidence", "method", "effective_sample_size"}
    assert manifest["files"] == ["samples.parquet", "lockin.parquet", "truth.parquet"]
    assert json.loads((out / "manifest.json").read_text())["truth_lockin"] == summary


def test_truth_results_do_not_depend_on_jobs(truth_run, tmp_path):
    path, out, _ = truth_run
    run(path, tmp_path / "two-jobs", jobs=2)
    assert_same_results(out, tmp_path / "two-jobs")


def test_screen_only_campaigns(tmp_path, capsys):
    path = write_campaign(tmp_path, samples=30, models={"screen": "sixdof", "truth": None})  # brute force
    manifest = run(path, tmp_path / "brute")
    assert manifest["truth_lockin"] is None and not (tmp_path / "brute" / "truth.parquet").exists()
    assert set(pd.read_parquet(tmp_path / "brute" / "lockin.parquet")["model"]) == {"sixdof"}
    locked = int(pd.read_parquet(tmp_path / "brute" / "samples.parquet")["locked_in"].sum())
    assert main(["gate", str(tmp_path / "brute"), "--max-probability", "0.99"]) == 0
    assert f"at sixdof fidelity ({locked} of 30 sixdof vehicles, method clopper-pearson)" in capsys.readouterr().out
    assert main(["gate", str(tmp_path / "brute"), "--fidelity", "truth"]) == 2
    assert "ran no truth model" in capsys.readouterr().err
    none = run(write_campaign(tmp_path, "none.yaml", samples=30, models={**TRUTH, "truth_samples": 0}), tmp_path / "none")
    assert none["truth_lockin"] is None


# The analytical program under another name, said to cost less than it.
CHEAP = replace(analytical.MODEL, name="analytical_cheap", label="cheap copy", cost=0.5, bench_size=1)


def test_a_cheaper_truth_is_said_and_run(tmp_path, capsys):
    register(CHEAP)
    try:
        path = write_campaign(tmp_path, samples=SEED_BLOCK, models={"screen": "analytical", "truth": "analytical_cheap",
                                                                    "truth_samples": 64})  # fmt: skip
        manifest = run(path, tmp_path / "run")
    finally:
        unregister("analytical_cheap")
    assert "cheaper than the screen" in capsys.readouterr().err
    # the same model as truth: the estimate is unbiased, and its bounds hold the screen's value
    truth, screen = manifest["truth_lockin"], manifest["lockin"]
    assert truth["ci_low"] <= screen["p_lockin"] <= truth["ci_high"]
    assert manifest["truth_agreement"]["classes"] == 1.0


@pytest.mark.parametrize(("override", "expected"), [
    ("models.truth_samples=5000", ["`models`", "truth_samples (5000) cannot exceed", f"({SEED_BLOCK})"]),
    ("models.truth=sixdoff", ["`models.truth`", "unknown model 'sixdoff'", "did you mean `sixdof`"]),
    ("models.screen=linearr", ["`models.screen`", "unknown model 'linearr'"]),
])  # fmt: skip
def test_bad_models_write_nothing(override, expected, tmp_path, capsys):
    path = write_campaign(tmp_path, samples=SEED_BLOCK, models=TRUTH)
    assert main(["run", str(path), "--out", str(tmp_path / "never"), "--set", override]) == 2
    err = capsys.readouterr().err
    assert all(text in err for text in expected) and "Traceback" not in err
    assert not (tmp_path / "never").exists()


def test_gate_at_truth_fidelity_names_the_model(truth_run, tmp_path, capsys):
    _, out, manifest = truth_run
    truth = manifest["truth_lockin"]
    for threshold, code in ((min(0.99, 2 * truth["ci_high"]), 0), (truth["ci_high"] / 2, 1)):
        junit = tmp_path / f"gate-{code}.xml"
        assert main(["gate", str(out), "--max-probability", str(threshold), "--junit", str(junit), "--json"]) == code
        verdict = json.loads(capsys.readouterr().out)
        assert verdict["verdict"] == ("PASS" if code == 0 else "FAIL") and verdict["model"] == "sixdof"
        assert (verdict["p_lockin"], verdict["ci_low"], verdict["ci_high"]) == pytest.approx(
            (truth["p_lockin"], truth["ci_low"], truth["ci_high"]), rel=1e-12)
        assert isinstance(verdict["runs"], int) and isinstance(verdict["vehicles"], int) and verdict["threshold"] == threshold
        assert f"at sixdof fidelity (40 sixdof runs over {SEED_BLOCK:,} analytical-screened vehicles, method {mf.METHOD})" in verdict["line"]
        text = junit.read_text()
        assert verdict["line"].replace("<", "&lt;").replace(">", "&gt;") in text and "agreement" not in text
        assert ("<failure" in text) == (code == 1)
    assert main(["gate", str(out), "--fidelity", "screen", "--max-probability", "0.99"]) == 0
    assert "at analytical fidelity" in capsys.readouterr().out
    # another confidence recomputes the truth bound from the strata
    assert main(["gate", str(out), "--confidence", "0.99", "--json", "--max-probability", "0.99"]) == 0
    assert json.loads(capsys.readouterr().out)["ci_high"] > truth["ci_high"]


def test_truth_results_do_not_depend_on_the_backend(truth_run, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    path, out, _ = truth_run
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        run(path, tmp_path / "dask", backend="dask", scheduler=cluster.scheduler_address)
    assert_same_results(out, tmp_path / "dask")


def test_gate_at_screen_fidelity_warns_when_the_truth_disagrees(truth_run, capsys):
    _, out, manifest = truth_run
    screen, truth = manifest["lockin"]["ci_high"], manifest["truth_lockin"]["ci_high"]
    between = (screen + truth) / 2  # one passes, the other fails
    code = main(["gate", str(out), "--fidelity", "screen", "--max-probability", f"{between:.6g}", "--max-disagreement", "0"])
    assert code == (0 if screen < between else 1)
    err = capsys.readouterr().err
    assert f"at sixdof fidelity the verdict would be {'FAIL' if code == 0 else 'PASS'}" in err
    assert ("disagree on the roll class" in err) == (manifest["truth_agreement"]["classes"] < 1)
    assert main(["gate", str(out), "--max-probability", f"{between:.6g}", "--max-disagreement", "0"]) == 1 - code
    assert capsys.readouterr().err == ""  # at the truth's fidelity the truth is the answer: nothing to warn about
