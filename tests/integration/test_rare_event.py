"""Rare events, allocation and sensitivity end to end, on the baseline campaign at small sizes:
`method: importance` against plain Monte Carlo, its files and the gate's bound; the allocate
and sensitivity commands, their JSON and their refusals."""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tolerance.campaign.runner import run_campaign
from tolerance.campaign.weighted import weighted_bounds
from tolerance.cli import main
from tolerance.gate import evaluate
from tolerance.models import analytical, register, unregister
from tolerance.specs.loading import SpecError
from tolerance.models.campaigns import load_campaign

BASELINE = Path(__file__).resolve().parents[2] / "configs" / "baseline-tolerances.yaml"
# The analytical screen: the fastest model, and the baseline's P ~ 3 % that the assertions rely on.
SCREEN = "models.screen=analytical"
SIZES = [SCREEN, "importance.runs_per_level=2048", "importance.final_runs=12288", "importance.target_cv=null"]
SMALL = [*SIZES, "models.truth=null"]


def run(out, overrides):
    campaign, vehicle = load_campaign(BASELINE, overrides)
    return run_campaign(campaign, vehicle, out, progress=False)


@pytest.fixture(scope="module")
def importance_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("rare") / "importance"
    return out, run(out, ["method=importance", *SMALL])


def test_importance_agrees_with_monte_carlo(importance_run, tmp_path):
    _, manifest = importance_run
    lock = manifest["lockin"]
    plain = run(tmp_path / "mc", [SCREEN, "samples=40960", "models.truth=null"])["lockin"]
    assert lock["method"] == "importance" and plain["method"] == "monte_carlo"
    assert lock["ci_low"] <= plain["ci_high"] and plain["ci_low"] <= lock["ci_high"]  # the joint bounds overlap
    assert lock["model_runs"] > lock["n"] == 12288 and 0 < lock["cv"] < 0.2
    assert plain["model_runs"] == 40960 and plain["cv"] == pytest.approx(np.sqrt((1 - plain["p_lockin"]) / plain["n_lockin"]))


def test_importance_files_can_be_audited(importance_run):
    out, manifest = importance_run
    samples = pd.read_parquet(out / "samples.parquet")
    assert len(samples) == manifest["lockin"]["model_runs"]
    final = samples[samples["stage"] == "final"]
    # the estimate is the mean of weight x event over the final stage, recomputable from the file
    assert np.mean(final["weight"] * final["event"]) == pytest.approx(manifest["lockin"]["p_lockin"], rel=1e-12)
    assert (final["event"] == (final["roll_class"] == "persistent_lockin")).all()
    proposal = json.loads((out / "proposal.json").read_text())
    d = len([c for c in samples.columns if c.startswith("z_")])
    covs = np.array(proposal["proposal"]["covs"])
    assert covs.shape[1:] == (d, d) == (5, 5) and covs.shape[0] == len(proposal["proposal"]["weights"])
    assert proposal["levels"][-1]["gamma"] == 1.0
    assert proposal["diagnostics"]["converged"] is manifest["lockin"]["converged"] is True
    # the pilot: the first level (the nominal density itself) and the defensive draws after it
    pilot = samples[samples["component"] == -1]
    assert (samples.loc[samples["level"] == 0, "component"] == -1).all()
    assert len(pilot) == proposal["diagnostics"]["pilot_runs"] > len(samples[samples["level"] == 0])


def test_gate_uses_the_weighted_bound(importance_run, capsys):
    out, manifest = importance_run
    lock = manifest["lockin"]
    verdict = evaluate(out, max_probability=0.5, confidence=0.99)
    assert verdict.passed and verdict.p_lockin == lock["p_lockin"] and verdict.method == "importance"
    assert verdict.model == lock["model"] == "analytical" and verdict.fidelity == lock["fidelity"] == "screen"
    assert verdict.ci_high == pytest.approx(weighted_bounds(lock["p_lockin"], lock["variance"], lock["n"], 0.99, 0.05)[1])
    assert evaluate(out).ci_high == pytest.approx(lock["ci_high"])
    assert main(["gate", str(out)]) == 1  # P ~ 3 % is far above the campaign's 1e-3
    assert "method importance" in capsys.readouterr().out


def test_allocate_meets_the_target_and_says_for_which_tolerances(tmp_path, capsys):
    out = tmp_path / "allocation"
    code = main(["allocate", str(BASELINE), "--set", SCREEN, "--model", "analytical", "--target", "0.01", "--confidence", "0.9", "--scale",
                 "tolerances.asymmetry.cn0.std", "--scale", "tolerances.asymmetry.cg_offset.radius.scale",
                 "--set", "importance.runs_per_level=1024", "--set", "importance.final_runs=8192", "--json", "--out", str(out)])  # fmt: skip
    assert code == 0
    found = json.loads(capsys.readouterr().out)
    assert found["confirmed"] and found["ci_high"] <= 0.01 and found["p_lockin"] > 0
    assert 0.5 < found["scale"] < 1.0  # baseline P ~ 3 %: tighter widths are needed
    assert found["tolerances"]["asymmetry.cn0"]["std"] == pytest.approx(0.00015 * found["scale"])
    assert "asymmetry.cm0" not in found["tolerances"]
    assert found["runs"] == sum(h["runs"] for h in found["history"])
    last = found["history"][-1]  # the answer is the last confirming run's scale and estimate
    assert last["run"] == "confirmation" and last["scale"] == found["scale"] and last["p"] == found["p_lockin"]
    curve = pd.read_csv(out / "curve.csv")
    traced = curve[curve["traced"]]
    assert traced["scale"].min() < found["scale"] < traced["scale"].max()
    assert np.all(np.diff(traced["p"]) > 0)  # wider widths, more lock-in, over this range
    assert (out / "allocation.png").stat().st_size > 10_000


def test_allocate_refuses_a_path_that_is_not_a_width(tmp_path, capsys):
    out = tmp_path / "never"
    code = main(["allocate", str(BASELINE), "--target", "1e-3", "--scale", "tolerances.asymmetry.cn0.mean", "--out", str(out)])
    assert code == 2 and "`mean` is not the width" in capsys.readouterr().err
    assert not out.exists()


def test_sensitivity_finds_the_tolerance_that_cannot_matter(tmp_path, capsys):
    clp = "tolerances.aero.table.0.clp_per_rad={dist: uniform, low: -1.0e-4, high: -0.99e-4}"
    code = main(["sensitivity", str(BASELINE), "--set", SCREEN, "--model", "analytical", "--set", clp, "--base-samples", "512",
                 "--json", "--out", str(tmp_path / "s")])  # fmt: skip
    assert code == 0
    found = json.loads(capsys.readouterr().out)["tolerances"]
    dummy = found["tolerances.aero.table.0.clp_per_rad"]
    assert dummy["total"]["lockin_margin"] < 0.02 and dummy["total"]["lockin"] < 0.02
    for key in ("asymmetry.cn0", "asymmetry.cm0", "asymmetry.cg_offset"):
        assert found[f"tolerances.{key}"]["total"]["lockin_margin"] > 0.2
    # halving the offset cuts P(lock-in) more than halving the tiny C_lp dispersion does
    assert found["tolerances.asymmetry.cg_offset"]["p_if_halved"] < 0.5 * dummy["p_if_halved"]
    assert (tmp_path / "s" / "sensitivity.png").exists()


def test_sensitivity_refuses_a_design_size_that_is_not_a_power_of_two(capsys):
    assert main(["sensitivity", str(BASELINE), "--base-samples", "1000"]) == 2
    assert "power of two" in capsys.readouterr().err


def test_gate_refuses_a_run_whose_levels_never_reached_lockin(tmp_path, capsys):
    out = tmp_path / "short"
    code = main(["run", str(BASELINE), "--out", str(out), "--json", "--set", SCREEN, "--set", "method=importance",
                 "--set", "importance.max_levels=1", "--set", "importance.runs_per_level=1024", "--set", "importance.final_runs=8192",
                 "--set", "tolerances.asymmetry.cn0.std=0.00005", "--set", "models.truth=null"])  # fmt: skip
    assert code == 0
    lock = json.loads(capsys.readouterr().out)["lockin"]
    assert lock["converged"] is False and lock["model_runs"] == 1024 + lock["n"]
    assert any(f.startswith("levels:") for f in lock["diagnostics"]["failed"])
    assert main(["gate", str(out), "--max-probability", "0.5"]) == 2  # never a PASS, whatever the bound
    err = capsys.readouterr().err
    assert "converged: false" in err and "never reached the event" in err and "plain Monte Carlo" in err
    assert "Traceback" not in err


def test_p_if_halved_reweighted_agrees_with_direct_runs(monkeypatch):
    from tolerance.campaign import sensitivity as module

    campaign, vehicle = load_campaign(BASELINE, ["method=importance", *SMALL])
    reweighted = module.sensitivity(campaign, vehicle, base_samples=64).halved
    monkeypatch.setattr(module, "HALVED_MIN_ESS", np.inf)  # every row by a direct run of the halved campaign
    direct = module.sensitivity(campaign, vehicle, base_samples=64).halved
    assert (reweighted["how"] == "reweighted").all() and direct["how"].str.startswith("direct").all()
    assert (direct["runs"] > 0).all()
    for a, b in zip(reweighted.itertuples(), direct.itertuples()):
        assert a.ci_low <= b.ci_high and b.ci_low <= a.ci_high, (a, b)


# The analytical program under another name, standing in for a costly truth model.
TRUTH = replace(analytical.MODEL, name="analytical_truth", label="stand-in truth", cost=10.0, bench_size=1)


def test_importance_samples_the_truth_model_when_asked(tmp_path):
    register(TRUTH)
    try:
        truth = ["models.truth=analytical_truth", "models.truth_samples=100", "importance.model=truth"]
        manifest = run(tmp_path / "truth", ["method=importance", *SIZES, *truth])
        verdict = evaluate(tmp_path / "truth")
        with pytest.raises(SpecError, match="only its truth estimate"):
            evaluate(tmp_path / "truth", fidelity="screen")
    finally:
        unregister("analytical_truth")
    assert manifest["lockin"]["model"] == "analytical_truth" and manifest["lockin"]["fidelity"] == "truth"
    assert manifest["truth_lockin"] is None  # no multi-fidelity phase: the truth was sampled directly
    assert verdict.fidelity == "truth" and verdict.model == "analytical_truth" and verdict.method == "importance"


def test_importance_of_the_truth_needs_a_truth_model():
    with pytest.raises(SpecError, match="no truth model"):
        load_campaign(BASELINE, ["method=importance", "models.truth=null", "importance.model=truth"])
