"""The multi-fidelity estimate against a held-out brute-force truth, and against alternatives.

    python scripts/multifidelity_compare.py MF_RUN BRUTE_RUN [--repeats 2000]

MF_RUN is a campaign run with a screen and truth runs; BRUTE_RUN the same campaign (same seed,
tolerances and samples) with `models.screen` the truth model and `models.truth=null`, so that
every sample has its truth outcome. Prints (1) the acceptance checks of the real run: its
estimate within its two-sided interval's width (twice the half-width) of the brute-force value,
and its upper bound against that of plain truth Monte Carlo with as many runs; (2) over
repeated draws of the truth runs from the brute-force population, for the same budget: bias,
standard deviation, mean upper bound and coverage (of the population's value) of this
estimator, of proportional stratified sampling with the same bounds, of plain Monte Carlo
with exact bounds, and of two-model multifidelity Monte Carlo (a control variate on the
screen's lock-in indicator, Peherstorfer, Willcox & Gunzburger 2016) with a normal bound.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from tolerance.campaign import multifidelity as mf
from tolerance.campaign.tables import clopper_pearson
from tolerance.campaign.store import run_inputs
from tolerance.campaign.lockin_table import STRATA as STRATA_TABLE
from tolerance.campaign.truth import plan


def load(mf_run: Path, brute_run: Path):
    manifest = json.loads((mf_run / "manifest.json").read_text())
    brute = json.loads((brute_run / "manifest.json").read_text())
    limits = list(manifest["campaign_spec"]["limits"])
    screen = pd.read_parquet(mf_run / "samples.parquet", columns=["sample_id", "roll_class", "locked_in", "lockin_margin", *limits])
    truth = pd.read_parquet(brute_run / "samples.parquet", columns=["sample_id", "locked_in"])
    if not np.array_equal(screen["sample_id"], truth["sample_id"]) or manifest["seed"] != brute["seed"]:
        raise SystemExit("the two runs do not hold the same samples (seed, samples)")
    return manifest, brute, screen, truth["locked_in"].to_numpy()


def real_run(manifest: dict, brute: dict) -> None:
    est, exact = manifest["truth_lockin"], brute["lockin"]
    confidence, runs = est["confidence"], est["runs"]
    width = est["ci_high"] - est["ci_low"]
    _, plain = clopper_pearson(int(round(exact["p_lockin"] * runs)), runs, confidence)
    print(f"brute force ({exact['model']}, {exact['n']:,} vehicles): P = {exact['p_lockin']:.5f} "
          f"[{exact['ci_low']:.5f}, {exact['ci_high']:.5f}]")
    print(f"multi-fidelity ({est['runs']:,} {est['model']} runs over {manifest['lockin']['model']}): P = {est['p_lockin']:.5f} "
          f"[{est['ci_low']:.5f}, {est['ci_high']:.5f}], effective sample size {est['effective_sample_size']:,.0f}")
    print(f"  |difference| {abs(est['p_lockin'] - exact['p_lockin']):.5f} <= 2 x half-width {width:.5f}: "
          f"{abs(est['p_lockin'] - exact['p_lockin']) <= width}")
    print(f"  upper bound {est['ci_high']:.5f} < plain Monte Carlo's with {runs:,} runs {plain:.5f}: {est['ci_high'] < plain}")


def repeated(mf_run: Path, manifest: dict, screen: pd.DataFrame, truth: np.ndarray, repeats: int, seed: int = 1) -> str:
    tables = pd.read_parquet(mf_run / "lockin.parquet")
    strata_rows = tables[tables["table"] == STRATA_TABLE]
    confidence, budget = manifest["truth_lockin"]["confidence"], manifest["truth_lockin"]["runs"]
    strata = plan(screen, run_inputs(manifest)[0]).strata  # the run's own strata, from its screen
    assert np.array_equal(strata.size, strata_rows["n"].to_numpy())
    h = strata.size.size
    size, truth_k = strata.size, np.bincount(strata.code, truth, h).astype(np.int64)
    n, p_true = truth.size, truth.mean()
    rng = np.random.default_rng(seed)
    rows = {}

    def stratified(runs):
        k = rng.hypergeometric(np.broadcast_to(truth_k, (repeats, h)), size - truth_k, np.broadcast_to(runs, (repeats, h)))
        e = mf.estimate(np.broadcast_to(size, k.shape), runs, k, confidence)
        return e["p"], e["high"]

    rows["this estimator"] = stratified(strata_rows["truth_runs"].to_numpy())
    rows["proportional stratified"] = stratified(np.maximum(mf.round_to_total(budget * strata.weight, budget, size), 1))
    plain, plain_high, cv, cv_high = (np.empty(repeats) for _ in range(4))
    x_all = screen["locked_in"].to_numpy(dtype=float)
    z = stats.norm.ppf(confidence)
    for r in range(repeats):
        pick = rng.choice(n, budget, replace=False)
        y, x = truth[pick].astype(float), x_all[pick]
        plain[r], plain_high[r] = y.mean(), clopper_pearson(int(y.sum()), budget, confidence)[1]
        cov = np.cov(y, x)
        alpha = cov[0, 1] / cov[1, 1] if cov[1, 1] > 0 else 0.0  # MFMC's optimal weight rho sigma_y / sigma_x
        rho2 = cov[0, 1] ** 2 / (cov[0, 0] * cov[1, 1]) if cov[0, 0] * cov[1, 1] > 0 else 0.0
        cv[r] = y.mean() + alpha * (x_all.mean() - x.mean())
        cv_high[r] = cv[r] + z * np.sqrt(cov[0, 0] / budget * (1 - (1 - budget / n) * rho2))
    rows["plain Monte Carlo (exact bound)"] = (plain, plain_high)
    rows["MFMC, control variate (normal bound)"] = (cv, cv_high)
    lines = ["| estimator | bias / P | SD / P | mean upper bound / P | coverage of the upper bound |", "|---|---|---|---|---|"]
    lines += [f"| {k} | {(p.mean() - p_true) / p_true:+.3f} | {p.std() / p_true:.3f} | {high.mean() / p_true:.3f} | "
              f"{np.mean(high >= p_true):.3f} |" for k, (p, high) in rows.items()]  # fmt: skip
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("mf_run", type=Path)
    parser.add_argument("brute_run", type=Path)
    parser.add_argument("--repeats", type=int, default=2000)
    args = parser.parse_args()
    manifest, brute, screen, truth = load(args.mf_run, args.brute_run)
    real_run(manifest, brute)
    print(f"\nover {args.repeats} draws of the truth runs from the brute-force population (P = {truth.mean():.5f}):")
    print(repeated(args.mf_run, manifest, screen, truth, args.repeats))


if __name__ == "__main__":
    main()
