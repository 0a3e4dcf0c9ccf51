"""Coverage of `method: importance` on a real campaign, seed after seed, against a known P.

Each seed is the campaign as `tolerance run CONFIG --set ... --seed k --out DIR` runs it, then
`tolerance gate DIR --max-probability LIMIT` (the same functions, in this process). One row a
seed goes to --csv (appended as each finishes, so a long study can be watched or stopped); the
summary says how often the one-sided upper and lower bounds covered the true P, each with its
own Clopper-Pearson interval, how often the gate passed, refused (converged: false) or failed,
and the estimates' mean, spread and model runs.

    python scripts/importance_coverage.py configs/tight-tolerances.yaml --true-p 3.63e-5 \
        --seeds 200-219 --limit 3e-5 --csv runs/tight-coverage.csv \
        --set models.screen=analytical --set models.truth=null --set method=importance

The true P of the tight campaign at the analytical model, 3.63e-5, is plain Monte Carlo over
8,192,000 vehicles (297 lock-ins; one-sided 95 % bounds 3.29-3.99e-5).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from tolerance.campaign.runner import run_campaign
from tolerance.campaign.tables import clopper_pearson
from tolerance.gate import evaluate
from tolerance.models.campaigns import load_campaign
from tolerance.specs.loading import SpecError


def seeds_of(text: str) -> list[int]:
    """'200-219' or '1,5,9' -> the seeds."""
    if "-" in text:
        first, last = (int(x) for x in text.split("-"))
        return list(range(first, last + 1))
    return [int(x) for x in text.split(",")]


def one_seed(config: Path, overrides: list[str], seed: int, limit: float, folder: Path) -> dict:
    campaign, vehicle = load_campaign(config, [*overrides, f"seed={seed}"])
    out = folder / f"seed-{seed}"
    lock = run_campaign(campaign, vehicle, out, progress=False)["lockin"]
    try:
        verdict = "PASS" if evaluate(out, max_probability=limit).passed else "FAIL"
    except SpecError:
        verdict = "REFUSED"
    diagnostics = lock.get("diagnostics") or {}
    return {"seed": seed, "p": lock["p_lockin"], "ci_low": lock["ci_low"], "ci_high": lock["ci_high"], "cv": lock["cv"],
            "model_runs": lock["model_runs"], "converged": lock["converged"], "gate": verdict,
            "pilot_events": diagnostics.get("pilot_events"), "failed": "; ".join(diagnostics.get("failed") or [])}  # fmt: skip


def summary(rows: pd.DataFrame, true_p: float, confidence: float = 0.95) -> str:
    """The study's figures, as lines of text."""
    n = len(rows)
    lines = [f"{n} seeds; true P {true_p:.3g}"]
    for name, covered in (("upper", rows["ci_high"] >= true_p), ("lower", rows["ci_low"] <= true_p)):
        k = int(covered.sum())
        low, high = clopper_pearson(k, n, 1 - (1 - confidence) / 2)
        lines.append(f"one-sided 95 % {name} bound covers: {k} of {n} ({100 * k / n:.0f} %; two-sided {100 * confidence:g} % "
                     f"Clopper-Pearson {100 * low:.0f}-{100 * high:.0f} %)")  # fmt: skip
    counts = rows["gate"].value_counts()
    lines.append("gate: " + ", ".join(f"{counts.get(v, 0)} {v}" for v in ("PASS", "FAIL", "REFUSED")))
    p = rows["p"].to_numpy()
    lines.append(f"estimates: mean {p.mean():.3g} (standard error {p.std(ddof=1) / np.sqrt(n):.2g}), median {np.median(p):.3g}, "
                 f"RMS relative error {np.sqrt(np.mean((p / true_p - 1) ** 2)):.3f}, reported CV {rows['cv'].min():.3f}-"
                 f"{rows['cv'].max():.3f} (mean {rows['cv'].mean():.3f})")  # fmt: skip
    lines.append(f"model runs a seed: {rows['model_runs'].min():,}-{rows['model_runs'].max():,} (mean {rows['model_runs'].mean():,.0f}); "
                 f"converged: {int(rows['converged'].sum())} of {n}")  # fmt: skip
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", type=Path)
    parser.add_argument("--true-p", type=float, required=True)
    parser.add_argument("--seeds", default="200-219")
    parser.add_argument("--limit", type=float, default=3e-5, help="the gate's --max-probability")
    parser.add_argument("--set", action="append", default=[], dest="overrides")
    parser.add_argument("--csv", type=Path, required=True, help="one row a seed, appended; seeds already in it are not rerun")
    args = parser.parse_args()
    done = pd.read_csv(args.csv) if args.csv.exists() else pd.DataFrame()
    with tempfile.TemporaryDirectory() as folder:
        for seed in seeds_of(args.seeds):
            if len(done) and seed in set(done["seed"]):
                continue
            row = pd.DataFrame([one_seed(args.config, args.overrides, seed, args.limit, Path(folder))])
            row.to_csv(args.csv, mode="a", header=not args.csv.exists(), index=False)
            print(row.to_string(index=False, header=False), flush=True)
    rows = pd.read_csv(args.csv)
    rows = rows[rows["seed"].isin(seeds_of(args.seeds))]
    print(summary(rows, args.true_p))


if __name__ == "__main__":
    main()
