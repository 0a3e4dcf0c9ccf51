"""`tolerance report` of an importance-sampled run (tolerance.report.weighted): the headline is
the gate's estimate and bounds, the trust checks and the proposal are shown, every figure loads
in a headless browser and names the model that flew its samples; a run whose estimate fails a
trust check is reported with the gate's refusal instead of a verdict."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tolerance.campaign.runner import run_campaign
from tolerance.cli import main
from tolerance.gate import evaluate
from tolerance.report.style import pct, pct_range
from tolerance.models.campaigns import load_campaign

from .test_report import CAMPAIGN, browser, check_text_sizes, open_page  # noqa: F401 (browser: a fixture)

# The analytical screen (the fastest model) at the sizes of tests/integration/test_rare_event.py.
SMALL = ["method=importance", "models.screen=analytical", "models.truth=null", "importance.runs_per_level=2048",
         "importance.final_runs=12288", "importance.target_cv=null"]  # fmt: skip


def reported(folder, overrides):
    campaign, vehicle = load_campaign(CAMPAIGN, overrides)
    run_campaign(campaign, vehicle, folder / "run", progress=False)
    assert main(["report", str(folder / "run"), "--out", str(folder / "report")]) == 0
    return folder / "run", folder / "report", json.loads((folder / "report" / "report.json").read_text())


@pytest.fixture(scope="module")
def weighted_report(tmp_path_factory):
    return reported(tmp_path_factory.mktemp("weighted"), SMALL)


def test_headline_is_the_gates_estimate_and_bounds(weighted_report, browser):  # noqa: F811
    run_dir, folder, record = weighted_report
    verdict = evaluate(run_dir)
    facts = open_page(browser, folder)  # no console error, every image loaded, no empty section
    check_text_sizes(folder, record, facts)
    assert [s["id"] for s in facts["sections"]] == ["summary", "trust", "proposal", "levels", "weighted"]
    card = facts["headline"][0]["text"]
    assert "at analytical program fidelity, importance-sampled" in card
    assert pct(verdict.p_lockin) in card and pct_range(verdict.ci_low, verdict.ci_high) in card
    assert record["verdict"] == verdict.line and record["method"] == "importance" and record["model"] == "analytical"
    checks = facts["tables"]["trust-checks"]
    assert [row[0] for row in checks[1:]] == ["levels", "effective events", "CV", "pilot coverage", "pilot CV"]
    assert {row[-1] for row in checks[1:]} <= {"passed", "not applicable"}
    # the proposal: the nominal share, then each fitted component with its centre in the fields' units
    proposal = json.loads((run_dir / "proposal.json").read_text())["proposal"]
    rows = facts["tables"]["proposal-table"]
    assert len(rows) == 2 + len(proposal["weights"]) and rows[1][1] == pct(proposal["defensive"])
    assert len(facts["tables"]["levels-table"]) == 1 + len(json.loads((run_dir / "proposal.json").read_text())["levels"])


def test_every_figure_is_weighted_and_names_its_model(weighted_report):
    run_dir, folder, record = weighted_report
    assert sorted(record["files"]) == ["index.html", "levels.png", "weighted-fields.png", "weighted-outcomes.png"]
    page = (folder / "index.html").read_text()
    for caption in ("Weighted histograms of the maximum load factor", "Weighted histograms of every perturbed field",
                    "The levels of the proposal"):  # fmt: skip
        start = page.index(caption)
        assert "analytical program" in page[start : page.index("</figcaption>", start)], caption


def test_the_weighted_limit_estimate_is_the_final_stages(weighted_report):
    import pandas as pd

    run_dir, folder, _ = weighted_report
    final = pd.read_parquet(run_dir / "samples.parquet").query("stage == 'final'")
    p = np.mean(final["weight"] * (final["max_load_factor_g"] > 10.0))
    assert pct(p) in (folder / "index.html").read_text()


def test_an_untrusted_estimate_is_shown_with_the_gates_refusal(tmp_path, browser):  # noqa: F811
    run_dir, folder, record = reported(tmp_path, [*SMALL, "importance.max_levels=1", "importance.runs_per_level=1024",
                                                  "importance.final_runs=8192"])  # fmt: skip
    assert record["verdict"] is None and "cannot be trusted" in record["refusal"]
    facts = open_page(browser, folder)
    states = {row[0]: row[-1] for row in facts["tables"]["trust-checks"][1:]}
    assert states["levels"] == "failed"
    assert "Not gated" in (folder / "index.html").read_text()
