"""A distribution defined here, in the test file alone (a triangular), works in a campaign, its
sampling, a run, the support check, width scaling and allocation: a distribution class owns its
maths and `register_distribution` is the only step (issue 19; `git diff --stat` of this change
shows this file only)."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
import pandas as pd
import pytest
from pydantic import model_validator
from scipy import stats

from tolerance.campaign.allocation import allocate
from tolerance.campaign.runner import run_campaign
from tolerance.campaign.sampling import sample_columns
from tolerance.campaign.widths import covers, default_paths, log_density_ratio, scaled
from tolerance.models.campaigns import load_campaign
from tolerance.specs.campaign import SEED_BLOCK
from tolerance.specs.distributions import Bounded
from tolerance.specs.tolerances import register_distribution, unregister_distribution
from tolerance.specs.loading import SpecError

BASELINE = Path(__file__).resolve().parents[2] / "configs" / "baseline-tolerances.yaml"
SCREEN = ["models.screen=analytical", "models.truth=null", "tables=[]"]
CN0 = {"dist": "triangular", "low": -2e-4, "mode": 1e-5, "high": 3e-4}


class Triangular(Bounded):
    """Lowest `low`, most likely `mode`, highest `high`: for a quantity known by its range and
    most likely value."""

    dist: Literal["triangular"]
    low: float
    mode: float
    high: float

    @model_validator(mode="after")
    def _ordered(self) -> Triangular:
        if not self.low <= self.mode <= self.high or self.low == self.high:
            raise ValueError(f"need low <= mode <= high with low < high, got {self.low}, {self.mode}, {self.high}")
        return self

    def frozen(self):
        return stats.triang((self.mode - self.low) / (self.high - self.low), loc=self.low, scale=self.high - self.low)

    width_field: ClassVar[None] = None

    @classmethod
    def scale_rule(cls, rule: dict[str, Any], s: float) -> dict[str, Any]:
        """Both ends scaled about the mode."""
        return {**rule, "low": rule["mode"] - s * (rule["mode"] - rule["low"]), "high": rule["mode"] + s * (rule["high"] - rule["mode"])}


@pytest.fixture(autouse=True)
def triangular():
    register_distribution(Triangular)
    yield
    unregister_distribution("triangular")


def rule(values: dict) -> str:
    return "{" + ", ".join(f"{k}: {v}" for k, v in values.items()) + "}"


def test_a_campaign_samples_it_with_its_own_quantiles():
    campaign, _ = load_campaign(BASELINE, [f"tolerances.asymmetry.cn0={rule(CN0)}", "samples=40960"])
    x = sample_columns(campaign, 0, campaign.samples)["asymmetry.cn0"]
    assert CN0["low"] <= x.min() and x.max() <= CN0["high"]
    frozen = stats.triang((CN0["mode"] - CN0["low"]) / (CN0["high"] - CN0["low"]), loc=CN0["low"], scale=CN0["high"] - CN0["low"])
    assert stats.kstest(x, frozen.cdf).pvalue > 1e-3  # the design's uniforms through its quantile function


def test_a_polar_radius_can_be_one_and_a_bad_rule_is_refused_by_name():
    campaign, _ = load_campaign(BASELINE, ["tolerances.asymmetry.cg_offset.radius={dist: triangular, low: 0, mode: 0.001, high: 0.004}",
                                           "samples=4096"])  # fmt: skip
    radius = sample_columns(campaign, 0, campaign.samples)["asymmetry.cg_offset.radius"]
    assert 0 <= radius.min() and radius.max() <= 0.004
    with pytest.raises(SpecError, match=r"tolerances\.asymmetry\.cn0.*need low <= mode <= high"):
        load_campaign(BASELINE, ["tolerances.asymmetry.cn0={dist: triangular, low: 1, mode: 0, high: 2}"])


def test_the_support_check_reads_its_tails():
    # a mass below 0 with probability (0 - low)^2 / ((high - low)(mode - low)) = 0.25 / (3.5 x 3.2) = 2.2e-2: refused
    with pytest.raises(SpecError, match=r"tolerances\.mass\.mass_slug.*\(triangular\) outside \(0, inf\] with probability 2\.2e-2"):
        load_campaign(BASELINE, ["tolerances.mass.mass_slug={dist: triangular, low: -0.5, mode: 2.7, high: 3.0}"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # within the field's range: no note at all
        load_campaign(BASELINE, ["tolerances.mass.mass_slug={dist: triangular, low: 2.6, mode: 2.7, high: 2.8}"])


def test_it_runs_and_its_width_scales_and_reweights(tmp_path):
    campaign, vehicle = load_campaign(BASELINE, [f"tolerances.asymmetry.cn0={rule(CN0)}", f"samples={SEED_BLOCK}", *SCREEN])
    manifest = run_campaign(campaign, vehicle, tmp_path / "run", progress=False)
    assert manifest["status"] == "complete" and manifest["lockin"]["n"] == SEED_BLOCK
    assert "tolerances.asymmetry.cn0" in default_paths(campaign)
    half = scaled(campaign, ["tolerances.asymmetry.cn0"], 0.5)
    t = half.tolerances["asymmetry.cn0"]
    assert (t.low, t.mode, t.high) == pytest.approx((-0.95e-4, 1e-5, 1.55e-4))
    assert covers(campaign, half) and not covers(half, campaign)
    columns = sample_columns(campaign, 0, SEED_BLOCK)
    ratio = np.exp(log_density_ratio(campaign, half, pd.DataFrame(columns)))
    assert np.mean(ratio) == pytest.approx(1.0, abs=0.1)  # a likelihood ratio averages 1 under the base


def test_allocation_scales_it(tmp_path):
    campaign, vehicle = load_campaign(BASELINE, [f"tolerances.asymmetry.cn0={rule(CN0)}", *SCREEN,
                                                 "importance.runs_per_level=1024", "importance.final_runs=8192"])  # fmt: skip
    found = allocate(campaign, vehicle, ["tolerances.asymmetry.cn0"], 0.02, 0.9, "analytical")
    assert found.confirmed and found.estimate.ci_high <= 0.02
    t = found.tolerances["asymmetry.cn0"]
    assert t["mode"] == CN0["mode"] and t["high"] - t["mode"] == pytest.approx(found.scale * (CN0["high"] - CN0["mode"]))
