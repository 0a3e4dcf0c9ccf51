"""`truth_samples: auto` end to end with a stand-in truth (the analytical program under another
name, so that the runs are cheap): the looks stop where the gate's question is decided, the
tables and the gate agree with the looks, the results do not depend on --jobs, and the bad
input and the budget notes of validate, --dry-run and the gate."""

import json
from dataclasses import replace

import pandas as pd
import pytest

from tolerance.campaign import sequential as seq
from tolerance.cli import main
from tolerance.gate import evaluate, figure
from tolerance.models import analytical, register, unregister
from tolerance.models.campaigns import load_campaign
from tolerance.specs.campaign import SEED_BLOCK
from tolerance.specs.loading import SpecError

from .test_campaign import assert_same_results, run, write_campaign

TRUTH = replace(analytical.MODEL, name="analytical_truth", label="stand-in truth", cost=10.0, bench_size=1)
AUTO = {"screen": "analytical", "truth": "analytical_truth", "truth_samples": "auto", "max_truth_samples": 3000}


@pytest.fixture(scope="module", autouse=True)
def stand_in_truth():
    register(TRUTH)
    yield
    unregister("analytical_truth")


def campaign(tmp_path, threshold, **models):
    return write_campaign(tmp_path, samples=2 * SEED_BLOCK, models={**AUTO, **models},
                          gate={"max_lockin_probability": threshold, "confidence": 0.95})  # fmt: skip


@pytest.mark.parametrize("threshold, verdict", [(0.3, "pass"), (0.01, "fail")])
def test_the_looks_stop_where_the_question_is_decided(tmp_path, threshold, verdict):
    path = campaign(tmp_path, threshold)
    manifest = run(path, tmp_path / "run")
    s = manifest["truth_lockin"]["sequential"]
    assert s["decision"] == verdict and s["look"] < len(s["looks"]) - 1  # decided before the cap
    truth = pd.read_parquet(tmp_path / "run" / "truth.parquet")
    assert len(truth) == manifest["truth_lockin"]["runs"] == s["looks"][s["look"]]
    g = evaluate(tmp_path / "run")
    assert g.passed == (verdict == "pass") and g.model == "analytical_truth" and g.runs == len(truth)
    assert (g.ci_low, g.ci_high) == pytest.approx((manifest["truth_lockin"]["ci_low"], manifest["truth_lockin"]["ci_high"]))
    # the stand-in truth is the screen: the screen's exact probability lies inside the bounds
    p = manifest["lockin"]["p_lockin"]
    assert g.ci_low <= p <= g.ci_high
    if verdict == "fail":
        assert g.ci_low >= threshold and "decided" in g.line


def test_auto_does_not_depend_on_the_workers(tmp_path):
    path = campaign(tmp_path, 0.3)
    run(path, tmp_path / "one")
    run(path, tmp_path / "two", jobs=2)
    assert_same_results(tmp_path / "one", tmp_path / "two")


def test_undecided_at_the_cap_is_a_fail(tmp_path, capsys):
    # P(lock-in) of these 8,192 samples is 0.0704: at a threshold beside it even all of them cannot decide
    path = campaign(tmp_path, 0.0705, max_truth_samples=2 * SEED_BLOCK)
    manifest = run(path, tmp_path / "run")
    s = manifest["truth_lockin"]["sequential"]
    assert s["decision"] == "undecided" and s["look"] == len(s["looks"]) - 1
    assert main(["gate", str(tmp_path / "run")]) == 1
    assert "undecided at" in capsys.readouterr().out


def test_bad_input(tmp_path):
    with pytest.raises(SpecError, match=r"models\.truth is null"):
        load_campaign(campaign(tmp_path, 0.01, truth=None))
    need = seq.fewest_auto_runs(1e-3, 0.95)
    with pytest.raises(SpecError, match=f"{need:,} truth runs"):
        load_campaign(campaign(tmp_path, 1e-3, max_truth_samples=need - 1))
    with pytest.raises(SpecError, match="importance.model: truth"):
        load_campaign(campaign(tmp_path, 1e-6))


def test_a_fixed_budget_that_cannot_pass_says_so(tmp_path, capsys):
    path = campaign(tmp_path, 1e-3, truth_samples=1000)
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "the gate cannot pass: 1,000 analytical_truth runs" in out and "at least 2,995 runs" in out
    assert main(["validate", str(path), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["can_pass"] is False and payload["truth_runs_to_pass"] == 2995
    assert main(["run", str(path), "--dry-run", "--out", str(tmp_path / "dry")]) == 0
    assert "the gate cannot pass" in capsys.readouterr().out and not (tmp_path / "dry").exists()


def test_bounds_read_on_their_side_of_the_threshold():
    assert figure(0.0010012, 0.001) == "0.001001" and figure(0.00099996, 0.001) == "0.00099996"
    assert figure(0.0019, 0.001) == "0.0019" and figure(0.001, 0.001) == "0.001"


def test_allocate_answers_at_the_truths_fidelity(tmp_path, capsys):
    """Traced on the screen, s* confirmed by a multi-fidelity run with truth_samples auto, whose
    gate passes; the JSON names the truth and says confirmed."""
    path = campaign(tmp_path, 0.01)
    out = tmp_path / "allocation"
    small = ["--set", "importance.runs_per_level=1024", "--set", "importance.final_runs=8192", "--set",
             "tolerances.asymmetry.cn0.mean=0"]  # fmt: skip
    assert main(["allocate", str(path), "--target", "0.01", *small, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "at analytical_truth fidelity" in text and "analytical (importance sampling)" in text
    found = json.loads((out / "report.json").read_text())  # what --json prints
    assert found["model"] == "analytical_truth" and found["confirmed"] and found["screen"]["model"] == "analytical"
    last = found["confirmations"][-1]
    assert last["scale"] == found["scale"] and found["ci_high"] < 0.01 and found["truth_runs"] >= last["runs"]
    assert evaluate(last["run_dir"]).passed and last["run_dir"].startswith(str(tmp_path / "allocation-truth"))
    assert found["tolerances"]["asymmetry.cn0"]["std"] == pytest.approx(0.0002 * found["scale"])


def test_sensitivity_confirms_its_halving_at_the_truths_fidelity(tmp_path, capsys):
    path = campaign(tmp_path, 0.3)
    assert main(["sensitivity", str(path), "--base-samples", "64", "--json", "--out", str(tmp_path / "s")]) == 0
    found = json.loads(capsys.readouterr().out)
    assert found["model"] == "analytical_truth" and found["indices_model"] == "analytical" and found["confirmed"]
    halved = {k: v["p_if_halved"] for k, v in found["tolerances"].items()}
    assert found["recommended"] == min(halved, key=halved.get)
    truth = found["p_if_halved_at_truth"]
    assert evaluate(truth["run_dir"]).passed and truth["ci_low"] <= truth["p_lockin"] <= truth["ci_high"] < 0.3


def test_a_fixed_budget_fail_says_how_many_runs_a_pass_takes(tmp_path, capsys):
    path = campaign(tmp_path, 1e-3, truth_samples=1000)
    quiet = ["tolerances.asymmetry.cn0.mean=0", "tolerances.asymmetry.cn0.std=1e-7", "tolerances.asymmetry.cm0.std=1e-7"]
    run(path, tmp_path / "run", quiet)
    assert main(["gate", str(tmp_path / "run")]) == 1
    line = capsys.readouterr().out
    need = int(line.split("takes at least ")[1].split(" ")[0].replace(",", ""))
    assert "undecided" in line and "(this run has 1,000)" in line and need >= seq.fewest_runs(1e-3, 0.95)
