"""A method's facts (tolerance.specs.methods, issue 19): the checks of a campaign ask them, never
the method's name. A design registered here with only some facts gets Method's defaults for the
others, and its own answers reach the budget, the memory estimate, the answer's model and the
design study's refusal."""

from __future__ import annotations

from pathlib import Path

import pytest

from tolerance.api import vehicle
from tolerance.campaign.design_study import run_study
from tolerance.campaign.designs import register_design, unregister_design
from tolerance.models.represented import blind_screen
from tolerance.specs.budget import budget_note
from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.limits import AGGREGATION_COPIES, OUTCOME_COLUMNS, memory_estimate
from tolerance.specs.loading import SpecError
from tolerance.specs.methods import IMPORTANCE, METHODS, Method, answer_model, method_of

REFERENCE = Path(__file__).resolve().parents[2] / "configs" / "reference-1969.yaml"


def spec(**changes) -> CampaignSpec:
    data = {"vehicle": "unused.yaml", "samples": 50_000, "seed": 1, "models": {"screen": "analytical", "truth": "sixdof",
            "truth_samples": 2000}, "tolerances": {"asymmetry.cn0": {"dist": "normal", "mean": 0.0, "std": 1e-4}}}  # fmt: skip
    return CampaignSpec.model_validate(data | changes)


class Levels:
    """A design that is not chunked and holds 777 runs, its other facts left to the defaults."""

    name = "levels"
    chunked = False

    def held_runs(self, campaign) -> int:
        return 777


@pytest.fixture
def levels():
    register_design(Levels())
    yield
    unregister_design("levels")


def test_the_built_in_methods_answer_as_their_runs_do():
    plain, importance = spec(), spec(method=IMPORTANCE, importance={"model": "truth"})
    assert answer_model(plain) == "sixdof" and answer_model(spec(models={"screen": "analytical"})) == "analytical"
    assert answer_model(importance) == "sixdof" and answer_model(spec(method=IMPORTANCE)) == "analytical"
    assert method_of(plain).held_runs(plain) == 50_000 and method_of(plain).batch_runs(plain) == plain.chunk_size
    settings = importance.importance
    assert method_of(importance).held_runs(importance) == settings.runs_per_level * settings.max_levels + settings.final_runs
    assert method_of(importance).batch_runs(importance) == settings.runs_per_level
    assert budget_note(importance) == (0, None) and budget_note(plain)[0] > 0  # importance sampling runs no truth


def test_a_registered_design_gets_the_defaults_it_leaves_out(levels):
    facts = METHODS["levels"]
    assert isinstance(facts, Method) and facts.description == "levels" and facts.weighted is False
    campaign = spec(method="levels")
    assert facts.held_runs(campaign) == 777 and facts.batch_runs(campaign) == min(campaign.chunk_size, 50_000)
    assert answer_model(campaign) == "sixdof"  # the default: the truth after the screen


def test_a_registered_designs_facts_reach_the_checks(levels):
    reference = vehicle(REFERENCE)
    plain, levelled = spec(), spec(method="levels")
    held = memory_estimate(plain, reference)["aggregation"] - memory_estimate(levelled, reference)["aggregation"]
    columns = len(plain.sampled_columns) + OUTCOME_COLUMNS
    assert held == AGGREGATION_COPIES * (50_000 - 777) * columns * 8  # 777 runs' rows held at its end, not 50,000
    assert blind_screen(levelled, reference) == blind_screen(plain, reference)
    importance = spec(method=IMPORTANCE)  # with a truth model it does not run: no truth phase
    assert memory_estimate(importance, reference)["truth"] == memory_estimate(spec(models={"screen": "analytical"}), reference)["truth"]
    assert memory_estimate(importance, reference)["truth"] < memory_estimate(plain, reference)["truth"]
    with pytest.raises(SpecError, match="compares plain Monte Carlo samples point by point"):
        run_study(levelled, reference, [], 3, Path("never"), lambda *a: None)
