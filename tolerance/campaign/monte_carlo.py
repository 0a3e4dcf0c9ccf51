"""The design `monte_carlo`: the screen model on every one of the campaign's `samples` (plain
Monte Carlo, exact Clopper-Pearson bounds), and with a truth model the stratified
multi-fidelity estimate of its truth runs where the screen's strata put them
(tolerance.campaign.multifidelity): a fixed budget, or the sequential budget of
truth_samples: auto that runs in looks until the gate's question is decided
(tolerance.campaign.sequential). The gate reads the truth's estimate (else the screen's), or
the screen's with --fidelity screen, with a warning when the truth's verdict differs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from tolerance.campaign import integrity, store
from tolerance.campaign import lockin_table as lt
from tolerance.campaign import multifidelity as mf
from tolerance.campaign import sequential as seq
from tolerance.campaign.designs import ProbabilityResult, bound_from, figure
from tolerance.campaign.tables import clopper_pearson
from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.loading import SpecError
from tolerance.specs.methods import MONTE_CARLO, Method
from tolerance.specs.vehicle import VehicleConfig

NAME = MONTE_CARLO
SCREEN_METHOD = "clopper-pearson"  # the screen's bounds, exact over every vehicle


class MonteCarlo(Method):
    """The design `monte_carlo` (tolerance.campaign.designs.Design), its facts Method's defaults."""

    name = NAME

    def plan_line(self, plan: dict) -> str:
        return f"  screen {plan['screen']} on every sample; " + (
            (f"truth {plan['truth']} in looks until the gate's question is decided, at most {plan['truth_runs']:,} runs (a pass"
             f" takes at least {plan['truth_runs_to_pass']:,})" if plan["truth_auto"] else
             f"truth {plan['truth']} on {plan['truth_runs']:,} of them") if plan["truth"] else "no truth model")  # fmt: skip

    def estimate(self, campaign: CampaignSpec, vehicle: VehicleConfig, todo: list[tuple[int, int]], truth_runs: int,
                 calibration) -> dict[str, float]:  # fmt: skip
        """Chunks, aggregation and truth runs, from the calibration's timings (tolerance.campaign.plan)."""
        out = {"sampling+physics": calibration.chunks(todo), "aggregation": calibration.aggregation(campaign.samples)}
        if truth_runs:
            out["truth runs"] = calibration.truth(campaign.models.truth_model, truth_runs)
        return out

    def run(self, campaign: CampaignSpec, vehicle: VehicleConfig, run_dir: Path, manifest: dict, how) -> ProbabilityResult:
        from tolerance.campaign.monte_carlo_run import run  # the run's machinery: not the gate's to import

        rows, block = run(campaign, vehicle, run_dir, manifest, how, self.name)
        result = _estimate(rows, {**manifest, **block}, campaign.models.screen, None, campaign.gate.confidence, run_dir / store.LOCKIN)
        return ProbabilityResult(**{**result.__dict__, "rows": rows, "manifest": block})

    def read(self, checked: integrity.CheckedRun, run_dir: Path, screen: str, fidelity: str | None, confidence: float,
             threshold: float, max_disagreement: float) -> ProbabilityResult:  # fmt: skip
        """The truth's estimate (the screen's with no truth model or with fidelity screen): its
        FAIL line says whether the question is decided, the screen's warns when the truth disagrees."""
        manifest, tables, path = checked.manifest, checked.tables, Path(run_dir) / store.LOCKIN
        result = _estimate(tables, manifest, screen, fidelity, confidence, path)
        truth = (manifest.get("truth_lockin") or {}).get("model")
        low, high, _ = result.bound(confidence)
        passed = high < threshold
        sequential = (manifest.get("truth_lockin") or {}).get("sequential")
        if result.fidelity == "truth" and not passed:
            detail = _fail_detail(tables, result, low, high, threshold, confidence, sequential)
        else:
            detail = ""
        warnings = _screen_warnings(manifest, tables, screen, truth, passed, threshold, confidence, max_disagreement, path) \
            if result.fidelity == "screen" and truth is not None else []  # fmt: skip
        return ProbabilityResult(**{**result.__dict__, "warnings": tuple(warnings), "detail": detail})


DESIGN = MonteCarlo()


def _estimate(tables: pd.DataFrame, manifest: dict, screen: str, fidelity: str | None, confidence: float,
              path: Path) -> ProbabilityResult:  # fmt: skip
    """The estimate at `fidelity` (default: the truth's when the run has one) from lockin.parquet's
    rows `tables` and the manifest; SpecError naming the file when its rows are unusable."""
    truth = (manifest.get("truth_lockin") or {}).get("model")
    fidelity = fidelity or ("truth" if truth is not None else "screen")
    screened = _screen(tables, screen, confidence, path)
    sequential = (manifest.get("truth_lockin") or {}).get("sequential")

    def estimate(at: float) -> dict:
        return _truth(tables, truth, at, path, sequential) if fidelity == "truth" else _screen(tables, screen, at, path)

    gated = estimate(confidence)
    return ProbabilityResult(gated["method"], gated["model"], fidelity, gated["runs"], gated["n_lockin"], float(gated["p_lockin"]),
                             screened["runs"], bound_from(estimate, confidence, gated))  # fmt: skip


def _screen(tables: pd.DataFrame, screen: str, confidence: float, path: Path) -> dict:
    rows = lt.select(tables, lt.OVERALL, screen)
    if len(rows) != 1 or int(rows["n"].iloc[0]) < 1:
        raise SpecError(f"{path} has no usable overall row of the screen {screen!r} (one row, n >= 1)")
    n, k = int(rows["n"].iloc[0]), int(rows["n_lockin"].iloc[0])
    low, high = clopper_pearson(k, n, confidence)
    return {"model": screen, "method": SCREEN_METHOD, "runs": n, "n_lockin": k, "p_lockin": k / n,
            "ci_low": low, "ci_high": high, "effective_sample_size": float(n)}  # fmt: skip


def _truth(tables: pd.DataFrame, model: str, confidence: float, path: Path, sequential: dict | None = None) -> dict:
    """The truth's estimate from the strata rows; with truth_samples: auto (`sequential`, the
    manifest's record) each bound at its share of the error at the look the run stopped."""
    strata = lt.select(tables, lt.STRATA, model)
    size, runs, events = (strata[c].to_numpy() for c in ("n", "truth_runs", "n_lockin"))
    if not len(strata) or (runs < 1).any() or (runs > size).any() or (events > runs).any() or (events < 0).any():
        raise SpecError(f"{path} has no usable strata of the truth {model!r} (each with 1 <= truth runs <= n)")
    upper, lower = _shares(sequential, path)
    est = seq.look_bounds(size, runs, events, confidence, upper, lower)
    return {"model": model, "method": mf.METHOD, "runs": int(runs.sum()), "n_lockin": int(events.sum()),
            "p_lockin": float(est["p"]), "ci_low": float(est["low"]), "ci_high": float(est["high"]),
            "effective_sample_size": float(mf.effective_sample_size(est["p"], est["high"], confidence))}  # fmt: skip


def _shares(sequential: dict | None, path: Path) -> tuple[float, float]:
    """(upper, lower) error shares of the look a sequential run stopped at; (1, 1) for a fixed budget."""
    try:
        return seq.stopped_shares(sequential)
    except ValueError as exc:
        raise SpecError(f"{path.parent / store.MANIFEST}: {exc}") from None


def _fail_detail(tables: pd.DataFrame, gated: ProbabilityResult, low: float, high: float, threshold: float, confidence: float,
                 sequential: dict | None) -> str:  # fmt: skip
    """What a FAIL at truth fidelity means: decided (the lower bound at or above the threshold),
    undecided at the cap of truth_samples: auto, or for a fixed budget the fewest truth runs
    that could ever show P < threshold over these strata (none locked in)."""
    if low >= threshold:
        return f"; lower bound {figure(low, threshold)} >= {threshold:g}: decided, P is above the threshold"
    if sequential is not None:
        return f"; undecided at {gated.runs:,} runs (max_truth_samples): {figure(low, threshold)} <= P <= {figure(high, threshold)}"
    strata = lt.select(tables, lt.STRATA, gated.model)
    size = strata["n"].to_numpy()
    screen = strata["screen_n_lockin"].to_numpy() if "screen_n_lockin" in strata else np.zeros(size.size)
    need = seq.fewest_stratified_runs(size, mf.screen_guess(size, screen), threshold, confidence, int(size.sum()))
    shown = f"{need:,}" if need is not None else f"more than the {int(size.sum()):,} samples"
    return (f"; undecided: {figure(low, threshold)} <= P <= {figure(high, threshold)}; showing P < {threshold:g} takes at least "
            f"{shown} {gated.model} runs over these strata even with none locked in (this run has {gated.runs:,}): "
            "set models.truth_samples: auto")


def _screen_warnings(manifest, tables, screen, truth, passed, threshold, confidence, max_disagreement, path) -> list[str]:
    """Gating the screen of a campaign with truth runs: say when the truth's verdict differs,
    or when the two models disagree on more than max_disagreement of the classes."""
    warnings = []
    other = _truth(tables, truth, confidence, path, (manifest.get("truth_lockin") or {}).get("sequential"))
    if (other["ci_high"] < threshold) != passed:
        warnings.append(
            f"warning: at {truth} fidelity the verdict would be {'PASS' if other['ci_high'] < threshold else 'FAIL'} "
            f"(P = {other['p_lockin']:.3g}, upper bound {other['ci_high']:.3g}); the screen {screen!r} is gated here"
        )
    agree = (manifest.get("truth_agreement") or {}).get("classes")
    if isinstance(agree, (int, float)) and 1 - agree > max_disagreement:
        warnings.append(
            f"warning: {truth} and {screen} disagree on the roll class of {100 * (1 - agree):.1f}% of the vehicles "
            f"(estimated from the truth runs; more than {100 * max_disagreement:g}%); see {store.TRUTH}"
        )
    return warnings
