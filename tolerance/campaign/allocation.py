"""Tolerance allocation: the largest common scale s on some tolerance widths at which the upper
bound on P(lock-in) meets a target.

P(s) is traced from one importance-sampling run at a reference scale s_ref (the campaign's
`importance` settings; tolerance.campaign.rare_event): its final-stage samples, drawn for the
widths at s_ref, are reweighted to the widths at s by the likelihood ratio of the tolerances
(tolerance.campaign.widths), w_s = w f_s(x)/f_ref(x). A scale counts as traced only where the
reweighted estimate stays well-behaved: at least MIN_ESS effective event samples (Kish) and a
CV of at most MAX_CV, and the widths at s draw nothing the reference widths could not. The
answer s* is where the upper bound first exceeds the target, going up in s (interpolated in
log-log between grid points). When s* is not inside the traced range, or lies more than
ABOVE_REFERENCE above s_ref (reweighting to wider widths is the less reliable direction), the
reference moves to the estimate (a little above it) and the run is repeated (at most
MAX_REFERENCES runs). A fresh, direct run at s*
then confirms it; if its own upper bound misses the target, s* is lowered along the curve's
slope, by the miss and by the run's own CV, and confirmed again (at most MAX_CONFIRMATIONS
runs; the answer is the last one's scale and estimate, `confirmed` says whether it met the
target and passed its diagnostics, tolerance.campaign.trust; a run that did not pass them is
repeated at the same scale with a fresh seed).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from tolerance.campaign.rare_event import importance_lockin
from tolerance.campaign.weighted import Estimate, estimate
from tolerance.campaign.widths import covers, log_density_ratio, scaled, width_values
from tolerance.models.campaigns import check_against_vehicle
from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.limits import check_memory
from tolerance.specs.methods import IMPORTANCE
from tolerance.specs.loading import SpecError
from tolerance.specs.vehicle import VehicleConfig

MIN_ESS = 50.0
MAX_CV = 0.3
GRID = np.exp(np.linspace(np.log(0.6), np.log(1.3), 29))  # traced scales, as multiples of s_ref
MAX_REFERENCES = 5
ABOVE_REFERENCE = 1.05  # s* may lie this far above s_ref; else the reference moves up to it
MAX_CONFIRMATIONS = 4
DEFAULT_SLOPE = 4.0  # d log P / d log s when the curve gives none (about that of the baseline)
ALLOCATION_KEY = 2**32 - 3


@dataclass
class Allocation:
    """scale : s*; estimate : the confirming run's at s*; curve : the traced P(s) of the last
    reference run (scale, p, ci_low, ci_high, cv, ess, ess_events, traced); reference_scale :
    its s_ref; tolerances : the named tolerances' rules at s*; confirmed : the confirming
    run's upper bound meets the target; runs : model runs of every run made; history : one
    row per run (what, scale, p, ci_high, cv, runs, converged: tolerance.campaign.importance)."""

    scale: float
    estimate: Estimate
    curve: pd.DataFrame
    reference_scale: float
    tolerances: dict
    confirmed: bool
    runs: int
    target: float
    confidence: float
    paths: list[str]
    history: list[dict] = field(default_factory=list)


def _seed(seed: int, run: int) -> int:
    return int(np.random.SeedSequence([seed, ALLOCATION_KEY, run]).generate_state(1)[0])


def trace(reference: CampaignSpec, samples: pd.DataFrame, paths: list[str], scales: np.ndarray, s_ref: float,
          confidence: float, defensive: float) -> pd.DataFrame:  # fmt: skip
    """P(s) at each scale (absolute, as multiples of the campaign's widths) by reweighting the
    final-stage samples of a run of `reference` (the widths at s_ref)."""
    final = samples[samples["stage"] == "final"]
    w, event = final["weight"].to_numpy(), final["event"].to_numpy(dtype=bool)
    rows = []
    for s in scales:
        other = scaled(reference, paths, s / s_ref)
        e = estimate(w * np.exp(log_density_ratio(reference, other, final)), event, confidence, defensive)
        traced = covers(reference, other) and e.ess_events >= MIN_ESS and e.cv <= MAX_CV
        rows.append({"scale": float(s), **{k: getattr(e, k) for k in ("p", "ci_low", "ci_high", "cv", "ess", "ess_events")},
                     "traced": bool(traced)})  # fmt: skip
    return pd.DataFrame(rows)


def crossing(curve: pd.DataFrame, target: float) -> tuple[float | None, float]:
    """(s*, slope) on the traced part of a curve: s* where ci_high first exceeds the target
    going up in s (None when it is not inside), the slope d log P / d log s of the traced part."""
    part = curve[curve["traced"] & (curve["p"] > 0)]
    slope = DEFAULT_SLOPE
    if len(part) >= 2:
        slope = float(np.polyfit(np.log(part["scale"]), np.log(part["p"]), 1)[0])
    s, high = part["scale"].to_numpy(), part["ci_high"].to_numpy()
    above = np.flatnonzero(high > target)
    if not above.size or above[0] == 0:
        return None, slope
    i = above[0]
    t = (np.log(target) - np.log(high[i - 1])) / (np.log(high[i]) - np.log(high[i - 1]))
    return float(np.exp(np.log(s[i - 1]) + t * (np.log(s[i]) - np.log(s[i - 1])))), slope


def _next_reference(curve: pd.DataFrame, target: float, s_ref: float, slope: float) -> float:
    """Where to run next when s* is not inside the traced range: extrapolated along the slope
    from the traced point nearest the target (from s_ref when nothing was traced)."""
    part = curve[curve["traced"] & (curve["p"] > 0)]
    if part.empty:
        return s_ref * (0.5 if curve["ci_high"].iloc[-1] > target else 2.0)
    nearest = part.iloc[int(np.argmin(np.abs(np.log(part["ci_high"] / target))))]
    step = np.log(target / nearest["ci_high"]) / max(slope, 0.5)
    return float(nearest["scale"] * np.exp(np.clip(step, -np.log(3), np.log(3))) * 1.1)


def allocate(campaign: CampaignSpec, vehicle: VehicleConfig, paths: list[str], target: float, confidence: float,
             model: str | None = None) -> Allocation:  # fmt: skip
    """The allocation of the widths at `paths` (see the module note) with `model`'s outcomes
    (default: CampaignSpec.importance_model)."""
    if not 0 < target < 1 or not 0 < confidence < 1:
        raise SpecError(f"--target and --confidence must lie in (0, 1), got {target} and {confidence}")
    campaign = campaign.model_copy(update={"gate": campaign.gate.model_copy(update={"confidence": confidence})})
    check_memory(campaign.model_copy(update={"method": IMPORTANCE}), vehicle)  # its runs are importance sampling's
    history, runs = [], 0

    def run(s: float, what: str):
        nonlocal runs
        at = scaled(campaign, paths, s).model_copy(update={"seed": _seed(campaign.seed, len(history))})
        check_against_vehicle(at, vehicle)
        result = importance_lockin(at, vehicle, model)
        runs += result.runs
        history.append({"run": what, "scale": s, "p": result.estimate.p, "ci_high": result.estimate.ci_high,
                        "cv": result.estimate.cv, "runs": result.runs, "converged": result.converged})  # fmt: skip
        return at, result

    s_ref, s_star = 1.0, None
    for _ in range(MAX_REFERENCES):
        reference, result = run(s_ref, "reference")
        curve = trace(reference, result.samples, paths, s_ref * GRID, s_ref, confidence, campaign.importance.defensive)
        s_star, slope = crossing(curve, target)
        if s_star is not None and s_star <= ABOVE_REFERENCE * s_ref:
            break
        s_ref = ABOVE_REFERENCE * s_star if s_star is not None else _next_reference(curve, target, s_ref, slope)
        s_star = None
    if s_star is None:
        raise SpecError(
            f"no scale found at which the {100 * confidence:g}% upper bound of P(lock-in) crosses {target:g} within "
            f"{MAX_REFERENCES} runs (last reference scale {s_ref:.3g}); check the target, or the widths named"
        )
    for attempt in range(MAX_CONFIRMATIONS):
        at, confirm = run(s_star, "confirmation")
        e = confirm.estimate
        if (e.ci_high <= target and confirm.converged) or attempt == MAX_CONFIRMATIONS - 1:
            break
        if confirm.converged:  # an untrusted run (tolerance.campaign.trust) is run again at the same scale, fresh seed
            # aim below the miss by the confirming run's own noise too, else its bound misses again half the time
            s_star *= float(np.exp((np.log(target / e.ci_high) - min(e.cv, 0.5)) / max(slope, 0.5)))
    return Allocation(s_star, confirm.estimate, curve, s_ref, width_values(at, paths),
                      confirm.estimate.ci_high <= target and confirm.converged, runs, target, confidence, list(paths), history)  # fmt: skip
