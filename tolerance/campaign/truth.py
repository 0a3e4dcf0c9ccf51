"""The truth phase of a campaign: which samples the truth model runs (seeded, stratified by the
screen; tolerance.campaign.multifidelity), and its tables: truth.parquet (the screen's and the
truth's figures side by side) and the truth rows of lockin.parquet."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from tolerance.campaign import lockin_table as lt
from tolerance.campaign import multifidelity as mf
from tolerance.campaign import sequential as seq
from tolerance.campaign.tables import count_columns, event_counts, outcome_events
from tolerance.physics.classify import CLASSES, PERSISTENT_LOCKIN, is_held
from tolerance.specs.campaign import SAMPLE_ID, CampaignSpec

COMPARED = ("roll_class", "delta_p_max_q_rad_s", "max_load_factor_g", "lockin_margin")
# Spawn key of the truth selection's generator, apart from every sampling block's (block indices >= 0).
TRUTH_KEY = (2**32 - 1,)


@dataclass(frozen=True)
class TruthPlan:
    """Where the truth runs go: the strata, runs per stratum (H,), the sorted sample rows run
    (m,), and the screen's lock-ins per stratum (H,)."""

    strata: mf.Strata
    runs: np.ndarray
    rows: np.ndarray
    screen_lockins: np.ndarray

    @property
    def stratum_of_run(self) -> np.ndarray:
        return self.strata.code[self.rows]


@dataclass(frozen=True)
class Screened:
    """The strata of a campaign's screened samples, the screen's lock-ins per stratum (H,) and
    every sample's priority (N,): a stratum's n_h runs are its n_h samples of lowest priority,
    so a larger n_h extends the same simple random sample."""

    strata: mf.Strata
    screen_lockins: np.ndarray
    priority: np.ndarray

    @property
    def guess(self) -> np.ndarray:
        return mf.screen_guess(self.strata.size, self.screen_lockins)

    def plan(self, runs: np.ndarray) -> TruthPlan:
        return TruthPlan(self.strata, runs, mf.select(self.strata.code, runs, self.priority), self.screen_lockins)


def screened(samples: pd.DataFrame, spec: CampaignSpec) -> Screened:
    """The strata of the screened samples (roll_class, lockin_margin), as many as the budget
    (the cap with truth_samples: auto) allows, and the priorities, drawn from
    SeedSequence(seed) with TRUTH_KEY: the choice of runs depends on nothing but the seed and
    the screen's results."""
    classes, _ = outcome_events(samples, spec)
    strata = mf.stratify(classes, samples["lockin_margin"].to_numpy(dtype=float), spec.models.truth_budget)
    screen_lockins = np.bincount(strata.code, classes == PERSISTENT_LOCKIN, strata.size.size).astype(np.int64)
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(spec.seed, spawn_key=TRUTH_KEY)))
    return Screened(strata, screen_lockins, rng.random(len(samples)))


def plan(samples: pd.DataFrame, spec: CampaignSpec) -> TruthPlan:
    """The truth runs of a campaign with a fixed budget from its screened samples: the
    allocation is the screen's guess (its lock-ins), each stratum's runs a random sample of it."""
    s = screened(samples, spec)
    return s.plan(mf.allocation(s.strata.size, s.guess, spec.models.truth_samples, spec.gate.confidence))


def sequential_design(s: Screened, spec: CampaignSpec) -> seq.Design:
    """The looks of truth_samples: auto over these strata, for the campaign's gate."""
    gate = spec.gate
    return seq.design(s.strata.size, s.guess, gate.max_lockin_probability, gate.confidence, spec.models.max_truth_samples)


def lockins_by_stratum(plan: TruthPlan, truth: pd.DataFrame, spec: CampaignSpec) -> np.ndarray:
    """The truth's persistent lock-ins among each stratum's runs (H,); `truth` in plan.rows order."""
    classes, _ = outcome_events(truth, spec)
    return np.bincount(plan.stratum_of_run, classes == PERSISTENT_LOCKIN, plan.runs.size).astype(np.int64)


def compare(plan: TruthPlan, screened: pd.DataFrame, truth: pd.DataFrame, screen: str, model: str,
            limits: tuple[str, ...] = ()) -> pd.DataFrame:  # fmt: skip
    """truth.parquet: one row per truth run, its `stratum`, `weight` (the vehicles it stands for,
    N_h / n_h), the screen's and the truth's figures side by side (columns prefixed with the
    model names, e.g. analytical_roll_class, sixdof_roll_class), `agree` when the classes agree."""
    stratum = plan.stratum_of_run
    table = {SAMPLE_ID: screened[SAMPLE_ID].to_numpy(), "stratum": stratum, "weight": (plan.strata.size / plan.runs)[stratum]}
    for column in dict.fromkeys([*COMPARED, *limits]):
        table[f"{screen}_{column}"] = screened[column].to_numpy()
        table[f"{model}_{column}"] = truth[column].to_numpy()
    out = pd.DataFrame(table)
    out["agree"] = out[f"{screen}_roll_class"].astype(str).to_numpy() == out[f"{model}_roll_class"].astype(str).to_numpy()
    return out


def agreement(table: pd.DataFrame, screen: str, model: str) -> dict[str, float | None]:
    """Estimates over all samples, from truth.parquet (each run weighted by the vehicles it
    stands for): `classes`, the share whose screen and truth classes agree; `lockin_confirmed`,
    the share of the screen's lock-ins that the truth holds at or ahead of resonance (None when
    the runs hold no screen lock-in)."""
    weight = table["weight"].to_numpy()
    locked = table[f"{screen}_roll_class"].astype(str).to_numpy() == CLASSES[PERSISTENT_LOCKIN]
    held = is_held(pd.Index(CLASSES).get_indexer(table[f"{model}_roll_class"].astype(str)))
    return {
        "classes": float(np.average(table["agree"], weights=weight)) if len(table) else None,
        "lockin_confirmed": float(np.average(held[locked], weights=weight[locked])) if locked.any() else None,
    }


def truth_tables(plan: TruthPlan, truth: pd.DataFrame, spec: CampaignSpec, model: str,
                 shares: tuple[float, float] = (1.0, 1.0)) -> pd.DataFrame:  # fmt: skip
    """The truth rows of lockin.parquet (tolerance.campaign.lockin_table's kinds truth and strata):

    - table OVERALL, `model` the truth model, `method` mf.METHOD: every event's probability
      at the truth's fidelity (multifidelity.estimate), `n` the samples, `truth_runs`, and
      `n_<event>` the truth events seen in the runs;
    - table STRATA, one row per stratum (`bin`): `screen_class` (or "all"),
      `lockin_margin_low` / `_high`, `n` = N_h, `weight` W_h, `truth_runs` n_h,
      `screen_n_lockin` (the screen's lock-ins among the N_h), the truth's counts `n_<event>`
      in the runs with their fraction and exact per-stratum bounds (method clopper-pearson).
    """
    strata, confidence = plan.strata, spec.gate.confidence
    tail = 1.0 - confidence  # the overall bounds at the look's error shares (upper, lower) with truth_samples: auto
    classes, limits = outcome_events(truth, spec)
    counts = event_counts(plan.stratum_of_run, strata.size.size, classes, limits)
    names = np.array([*CLASSES, "all"], dtype=object)[strata.screen_class]  # ALL_CLASSES = -1 -> "all"
    low_margin, high_margin = lt.edge_columns("lockin_margin")
    overall = {"table": [lt.OVERALL], "bin": [0], "model": [model], "method": [mf.METHOD], "n": [strata.size.sum()],
               "truth_runs": [plan.runs.sum()]}  # fmt: skip
    rows = {"table": lt.STRATA, "bin": np.arange(strata.size.size), "model": model, "method": "clopper-pearson",
            "screen_class": names, low_margin: strata.margin_low, high_margin: strata.margin_high,
            "n": strata.size, "truth_runs": plan.runs, "weight": strata.weight, "screen_n_lockin": plan.screen_lockins}  # fmt: skip
    for name, k in counts.items():
        high, low = (mf.estimate(strata.size, plan.runs, k, 1.0 - tail * share) for share in shares)
        column = lt.event_columns(name)
        overall |= {column["n"]: [k.sum()], column["p"]: [high["p"]], column["low"]: [low["low"]], column["high"]: [high["high"]]}
        rows |= count_columns(name, k, plan.runs, confidence)
    events = list(counts)
    return lt.stack([lt.rows("truth", overall, events), lt.rows("strata", rows, events)])
