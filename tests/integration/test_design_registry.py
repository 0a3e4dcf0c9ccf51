"""A design (estimator) defined here, in the test file alone, runs through `tolerance run`,
`--dry-run`, `tolerance gate` and `tolerance report`: plain Monte Carlo of the screen with
Wilson score bounds, registered with `register_design` (issue 19; `git diff --stat` of this
change shows this file only)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest
from scipy import stats

from tolerance.campaign import monte_carlo_run
from tolerance.campaign.designs import ProbabilityResult, bound_from, register_design, unregister_design
from tolerance.campaign.integrity import checked_run
from tolerance.cli import main
from tolerance.specs.campaign import SEED_BLOCK

BASELINE = Path(__file__).resolve().parents[2] / "configs" / "baseline-tolerances.yaml"
SETS = ["--set", "method=wilson", "--set", "models.screen=analytical", "--set", "models.truth=null", "--set", "tables=[]",
        "--samples", str(SEED_BLOCK)]  # fmt: skip
METHOD = "wilson-score"


def wilson(k: int, n: int, confidence: float) -> dict:
    """The Wilson score interval of k of n at a two-sided `confidence` (each side (1 - c)/2)."""
    z = stats.norm.ppf(0.5 + confidence / 2)
    centre, half = (k + z**2 / 2) / (n + z**2), z / (n + z**2) * math.sqrt(k * (n - k) / n + z**2 / 4)
    return {"ci_low": max(centre - half, 0.0), "ci_high": min(centre + half, 1.0), "effective_sample_size": float(n)}


class Wilson:
    """The screen on every sample, as monte_carlo runs it, gated by the Wilson score interval."""

    name = "wilson"
    description = "plain Monte Carlo of the screen, Wilson score bounds"
    chunked = True

    def sampled_model(self, campaign):
        return campaign.models.screen

    def truth_model(self, campaign):
        return None

    def plan_line(self, plan: dict) -> str:
        return f"  method wilson: screen {plan['screen']} on every sample, Wilson score bounds"

    def estimate(self, campaign, vehicle, todo, truth_runs, calibration) -> dict[str, float]:
        return {"sampling+physics": calibration.chunks(todo), "aggregation": calibration.aggregation(campaign.samples)}

    def run(self, campaign, vehicle, run_dir, manifest, how) -> ProbabilityResult:
        rows, block = monte_carlo_run.run(campaign, vehicle, run_dir, manifest, how, self.name)
        return ProbabilityResult(**{**self._result(rows, campaign.models.screen, campaign.gate.confidence).__dict__,
                                    "rows": rows, "manifest": block})  # fmt: skip

    def read(self, checked, run_dir, screen, fidelity, confidence, threshold, max_disagreement) -> ProbabilityResult:
        return self._result(checked.tables, screen, confidence)

    @staticmethod
    def _result(tables: pd.DataFrame, screen: str, confidence: float) -> ProbabilityResult:
        row = tables[(tables["table"] == "overall") & (tables["model"] == screen)].iloc[0]
        k, n = int(row["n_lockin"]), int(row["n"])
        return ProbabilityResult(METHOD, screen, "screen", n, k, k / n, n, bound_from(lambda at: wilson(k, n, at), confidence,
                                 wilson(k, n, confidence)))  # fmt: skip


@pytest.fixture(autouse=True)
def registered():
    register_design(Wilson())
    yield
    unregister_design("wilson")


def test_a_registered_design_plans_runs_gates_and_reports(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(BASELINE), *SETS, "--out", str(out), "--dry-run", "--json"]) == 0
    plan = json.loads(capsys.readouterr().out)
    assert plan["method"] == "wilson" and plan["chunks"] == 1 and set(plan["estimated_s"]) >= {"sampling+physics", "aggregation"}
    assert main(["run", str(BASELINE), *SETS, "--out", str(out), "--dry-run"]) == 0
    assert "method wilson: screen analytical on every sample, Wilson score bounds" in capsys.readouterr().out
    assert not out.exists()

    assert main(["run", str(BASELINE), *SETS, "--out", str(out)]) == 0
    capsys.readouterr()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["lockin"]["method"] == "wilson" and manifest["lockin"]["n"] == SEED_BLOCK

    code = main(["gate", str(out), "--json", "--confidence", "0.9"])
    verdict = json.loads(capsys.readouterr().out)
    overall = checked_run(out).tables.iloc[0]
    expected = wilson(int(overall["n_lockin"]), SEED_BLOCK, 0.9)
    assert verdict["method"] == METHOD and verdict["ci_high"] == pytest.approx(expected["ci_high"], rel=1e-12)
    assert code == (0 if expected["ci_high"] < verdict["threshold"] else 1)  # the baseline's P ~ 3 %: a FAIL at 1e-3
    assert "method wilson-score" in verdict["line"]

    assert main(["report", str(out), "--out", str(tmp_path / "report")]) == 0
    assert "method wilson-score" in (tmp_path / "report" / "index.html").read_text()


def test_an_unregistered_method_is_refused_naming_the_known_ones(tmp_path, capsys):
    unregister_design("wilson")
    assert main(["run", str(BASELINE), *SETS, "--out", str(tmp_path / "never")]) == 2
    err = capsys.readouterr().err
    assert "method" in err and "monte_carlo, importance" in err and "wilson" in err
