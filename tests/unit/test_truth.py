"""Choice of the truth runs and the tables made of them."""

import numpy as np
import pandas as pd
import pytest

from tolerance.campaign import multifidelity as mf
from tolerance.campaign.lockin_table import STRATA as STRATA_TABLE
from tolerance.campaign.truth import agreement, compare, plan, truth_tables
from tolerance.physics.classify import CLASSES
from tolerance.specs.campaign import CampaignSpec


def campaign(budget=60, seed=3, limits=None):
    return CampaignSpec.model_validate({
        "vehicle": "unused.yaml", "samples": 5000, "seed": seed, "limits": limits or {},
        "tolerances": {"asymmetry.cn0": {"dist": "normal", "mean": 0.0, "std": 1e-4}},
        "models": {"screen": "analytical", "truth": "sixdof", "truth_samples": budget},
    })  # fmt: skip


def screened(n=5000, seed=0):
    rng = np.random.default_rng(seed)
    margin = rng.gamma(2.0, 0.3, n)
    codes = np.where(margin > 1.0, 0, rng.integers(2, len(CLASSES), n))
    return pd.DataFrame({"sample_id": np.arange(n), "roll_class": pd.Categorical.from_codes(codes, CLASSES),
                         "lockin_margin": margin, "delta_p_max_q_rad_s": margin, "max_load_factor_g": 2 * margin})  # fmt: skip


def test_plan_is_seeded_and_spends_the_budget():
    samples = screened()
    first = plan(samples, campaign())
    assert first.rows.size == 60 == first.runs.sum() and np.all(np.diff(first.rows) > 0)
    assert np.array_equal(np.bincount(first.stratum_of_run, minlength=first.runs.size), first.runs)
    assert np.array_equal(first.rows, plan(samples, campaign()).rows)
    assert not np.array_equal(first.rows, plan(samples, campaign(seed=4)).rows)
    # the screen's lock-ins are counted per stratum, and every stratum is run
    assert first.screen_lockins.sum() == (samples["roll_class"] == "persistent_lockin").sum()
    assert np.all(first.runs >= 1)


def test_runs_within_a_stratum_are_uniform():
    """Over seeds, each sample of a stratum is run equally often (a simple random sample)."""
    samples = screened(2000)
    hits = np.zeros(len(samples))
    for seed in range(200):
        hits[plan(samples, campaign(budget=40, seed=seed)).rows] += 1
    strata = plan(samples, campaign(budget=40)).strata
    share = (plan(samples, campaign(budget=40)).runs / strata.size)[strata.code]
    expected = 200 * share
    z = (hits - expected) / np.sqrt(expected * (1 - share))
    assert abs(z.mean()) < 0.1 and 0.8 < z.std() < 1.2


def truth_of(rows: pd.DataFrame, lockins: np.ndarray) -> pd.DataFrame:
    codes = np.where(lockins, 0, len(CLASSES) - 1)
    return rows.assign(roll_class=pd.Categorical.from_codes(codes, CLASSES)).reset_index(drop=True)


def test_truth_table_and_agreement():
    samples = screened()
    p = plan(samples, campaign(limits={"max_load_factor_g": 1.5}))
    rows = samples.iloc[p.rows]
    truth = truth_of(rows, rows["lockin_margin"].to_numpy() > 1.3)
    table = compare(p, rows, truth, "analytical", "sixdof", ("max_load_factor_g",))
    assert list(table.columns[:3]) == ["sample_id", "stratum", "weight"]
    assert {"analytical_roll_class", "sixdof_roll_class", "analytical_max_load_factor_g", "sixdof_lockin_margin"} <= set(table)
    assert table["weight"].sum() == pytest.approx(len(samples))
    shares = agreement(table, "analytical", "sixdof")
    # the weighted agreement estimates the share of all samples whose classes agree
    assert shares["classes"] == pytest.approx(np.average(table["agree"], weights=table["weight"]))
    locked = table["analytical_roll_class"] == "persistent_lockin"
    confirmed = table["sixdof_roll_class"] == "persistent_lockin"
    assert shares["lockin_confirmed"] == pytest.approx(np.average(confirmed[locked], weights=table["weight"][locked]))


def test_truth_rows_of_the_lockin_table():
    samples, spec = screened(), campaign(limits={"max_load_factor_g": 1.5})
    p = plan(samples, spec)
    rows = samples.iloc[p.rows]
    truth = truth_of(rows, rows["lockin_margin"].to_numpy() > 1.3)
    table = truth_tables(p, truth, spec, "sixdof")
    overall, strata = table.iloc[0], table[table["table"] == STRATA_TABLE]
    assert overall["model"] == "sixdof" and overall["method"] == mf.METHOD and overall["truth_runs"] == spec.models.truth_samples
    assert len(strata) == p.runs.size and np.array_equal(strata["truth_runs"], p.runs) and np.array_equal(strata["n"], p.strata.size)
    k = np.bincount(p.stratum_of_run, truth["roll_class"] == "persistent_lockin", p.runs.size)
    assert np.array_equal(strata["n_lockin"], k) and overall["n_lockin"] == k.sum()
    assert overall["p_lockin"] == pytest.approx((p.strata.weight * k / p.runs).sum())
    assert set(strata["screen_class"]) <= {*CLASSES, "all"}
    limit = np.bincount(p.stratum_of_run, truth["max_load_factor_g"] > 1.5, p.runs.size)
    assert overall["p_max_load_factor_g"] == pytest.approx((p.strata.weight * limit / p.runs).sum())
    assert (strata["ci_low"] <= strata["p_lockin"]).all() and (strata["p_lockin"] <= strata["ci_high"]).all()
