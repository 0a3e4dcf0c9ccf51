"""A design answer confirmed at the truth's fidelity: a multi-fidelity campaign run with
`truth_samples: auto` and gated (tolerance.campaign.sequential), for `tolerance allocate`'s s*
and `tolerance sensitivity`'s halved tolerance.

The screen traces cheaply where the answer lies; the truth decides whether it holds. The first
truth run is at the scale where the screen's curve gives AIM times the target (a decision in a few
thousand truth runs); a scale whose truth run FAILs (or stays undecided) is lowered along the
traced curve's slope by the miss and confirmed again, at most MAX_CONFIRMATIONS runs. Every run is kept in its own directory
(`tolerance gate` and `tolerance report` read it), and a directory already complete for the same
campaign is read, not rerun.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from tolerance.campaign.allocation import allocate, crossing
from tolerance.campaign.runner import run_campaign
from tolerance.campaign.widths import scaled, width_values
from tolerance.gate import evaluate
from tolerance.models.campaigns import check_against_vehicle
from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.methods import MONTE_CARLO
from tolerance.specs.vehicle import VehicleConfig

MAX_CONFIRMATIONS = 3
# The first truth run aims at a truth P of this share of the target along the screen's curve: at
# a fifth of its threshold the sequential design decides in about 9,000-10,000 runs, at half of it
# in about 18,000 and often not at all (docs/multifidelity.md): the scale the truth confirms is
# a little below the largest that would pass, the price of deciding it.
AIM = 0.25
UNDECIDED_STEP = 0.85  # an undecided run: the scale is lowered by this factor
MIN_SLOPE = 0.5  # d log P / d log s used at least, so that a flat traced curve cannot stall the search


def truth_run(campaign: CampaignSpec, vehicle: VehicleConfig, run_dir: Path, jobs: int) -> dict:
    """Run `campaign` as a multi-fidelity Monte Carlo campaign with truth_samples: auto into run_dir (or read it, when complete for the
    same campaign) and gate it: the verdict's payload, with the run directory and truth runs."""
    data = campaign.model_dump()
    at = CampaignSpec.model_validate({**data, "method": MONTE_CARLO, "models": {**data["models"], "truth_samples": "auto"}})
    check_against_vehicle(at, vehicle)  # its answer is the truth's: fields the truth must represent
    manifest = run_campaign(at, vehicle, run_dir, jobs=jobs, resume=True, progress=False)
    verdict = evaluate(run_dir)
    seconds = (manifest.get("timings_s") or {}).get("total_s") if not manifest.get("nothing_to_do") else 0.0
    return {**verdict.payload(), "run_dir": str(run_dir), "seconds": seconds,
            "decision": (manifest["truth_lockin"].get("sequential") or {}).get("decision")}  # fmt: skip


def confirm_scale(campaign: CampaignSpec, vehicle: VehicleConfig, paths: list[str], scale: float, slope: float,
                  target: float, confidence: float, folder: Path, jobs: int = 1) -> tuple[float, dict, list[dict]]:  # fmt: skip
    """(s, the truth's verdict at s, every confirmation) starting from the screen's s*: the gate
    at `target` and `confidence`, the widths at `paths` times s; s lowered until a run PASSes."""
    gate = campaign.gate.model_copy(update={"max_lockin_probability": target, "confidence": confidence})
    history = []
    for attempt in range(MAX_CONFIRMATIONS):
        at = scaled(campaign, paths, scale).model_copy(update={"gate": gate})
        found = truth_run(at, vehicle, Path(folder) / f"s-{scale:.4g}", jobs)
        history.append({"scale": scale, **{k: found[k] for k in ("verdict", "p_lockin", "ci_low", "ci_high", "runs", "model",
                                                                  "run_dir", "seconds", "decision")}})  # fmt: skip
        if found["verdict"] == "PASS" or attempt == MAX_CONFIRMATIONS - 1:
            break
        if found["decision"] == "fail" and found["p_lockin"] > 0:  # decided above: aim at a third of the target
            step = np.log(target / (3 * found["p_lockin"])) / max(slope, MIN_SLOPE)
        else:  # undecided: near the target, a small step
            step = np.log(UNDECIDED_STEP)
        scale *= float(np.exp(min(step, np.log(UNDECIDED_STEP))))
    return scale, found, history


def allocate_at_truth(campaign: CampaignSpec, vehicle: VehicleConfig, paths: list[str], target: float, confidence: float,
                      folder: Path, jobs: int = 1):  # fmt: skip
    """tolerance.campaign.allocation.allocate traced on the screen (importance sampling), its s*
    confirmed at the truth's fidelity (confirm_scale): (the screen's Allocation, s, the truth's
    verdict at s, the confirmations)."""
    found = allocate(campaign, vehicle, paths, target, confidence, campaign.models.screen)
    _, slope = crossing(found.curve, target)
    start = found.scale * AIM ** (1 / max(slope, MIN_SLOPE))
    scale, verdict, history = confirm_scale(campaign, vehicle, paths, start, slope, target, confidence, folder, jobs)
    return found, {"scale": scale, "verdict": verdict, "confirmations": history}


def answers_at_truth(campaign: CampaignSpec, model: str | None) -> bool:
    """Whether a design command answers at the truth's fidelity by a multi-fidelity run: the
    campaign has a truth model, no --model chose another, and the importance sampler does not
    sample the truth itself (importance.model: truth, already at its fidelity)."""
    return model is None and campaign.models.truth_model is not None and campaign.importance_model != campaign.models.truth


def truth_answer(payload: dict, campaign: CampaignSpec, paths: list[str], truth: dict) -> dict:
    """allocate's JSON with the truth's answer (allocate_at_truth's `truth`): its model, scale,
    bounds and `confirmed`; the screen's figures under `screen`."""
    screen = {k: payload[k] for k in ("model", "scale", "p_lockin", "ci_low", "ci_high", "cv", "runs", "confirmed")}
    verdict, history = truth["verdict"], truth["confirmations"]
    return payload | {"model": verdict["model"], "scale": truth["scale"], "p_lockin": verdict["p_lockin"], "ci_low": verdict["ci_low"],
                      "ci_high": verdict["ci_high"], "confirmed": verdict["verdict"] == "PASS", "screen": screen,
                      "truth_runs": sum(c["runs"] for c in history), "confirmations": history,
                      "tolerances": width_values(scaled(campaign, paths, truth["scale"]), paths)}  # fmt: skip


def allocation_lines(payload: dict, traced, paths: list[str]) -> list[str]:
    """What `allocate` prints, each figure with its model (the truth's answer first, when confirmed at it)."""
    screen = payload.get("screen") or payload
    lines = [f"{payload['campaign']}: widths of {', '.join(paths)} times s* = {payload['scale']:.4g} meet P(lock-in) <= "
             f"{payload['target']:g} at {100 * payload['confidence']:g}% confidence at {payload['model']} fidelity"
             + ("" if payload["confirmed"] else " (NOT confirmed: the confirming run's bound misses the target or its diagnostics failed)")]  # fmt: skip
    for c in payload.get("confirmations", []):
        lines.append(f"  {c['model']} multi-fidelity run at s = {c['scale']:.4g} (truth_samples auto): {c['verdict']}, P = "
                     f"{c['p_lockin']:.3g}, one-sided bounds {c['ci_low']:.3g} .. {c['ci_high']:.3g}, {c['runs']:,} {c['model']} "
                     f"runs -> {c['run_dir']}")  # fmt: skip
    lines += [f"  {screen['model']} (importance sampling) at its s* = {screen['scale']:.4g}: P = {screen['p_lockin']:.3g}"
              f" (CV {screen['cv']:.2f}), one-sided bounds {screen['ci_low']:.3g} .. {screen['ci_high']:.3g}",
              "  the tolerances at s*: " + "; ".join(f"{k}: {v}" for k, v in payload["tolerances"].items()),
              f"  P(s) at {screen['model']} fidelity from one importance-sampling run at s = {payload['reference_scale']:.3g},"
              " reweighted (traced where the event ESS >= 50 and CV <= 0.3):",
              "       s         P     upper   ESS(events)"]  # fmt: skip
    lines += [f"  {r.scale:6.3f}  {r.p:8.3g}  {r.ci_high:8.3g}  {r.ess_events:8.0f}" for r in traced.itertuples()]
    lines.append(f"  {screen['runs']:,} {screen['model']} runs" + (f", {payload['truth_runs']:,} {payload['model']} runs"
                 if "truth_runs" in payload else "") + (f"; figure and table -> {payload['out']}" if payload["out"] else ""))  # fmt: skip
    return lines


def halving_at_truth(campaign: CampaignSpec, vehicle: VehicleConfig, halved: pd.DataFrame, folder: Path, jobs: int = 1) -> dict:
    """`tolerance sensitivity`'s recommendation at the truth's fidelity: the tolerance whose
    halving drops the screen's P most (`halved`: Sensitivity.halved), the campaign with it
    halved run by truth_run at the campaign's own gate. The JSON's truth fields."""
    rows = halved[np.isfinite(halved["p_if_halved"])]
    best = str(rows.loc[rows["p_if_halved"].idxmin(), "tolerance"])
    found = truth_run(scaled(campaign, [best], 0.5), vehicle, Path(folder) / f"{best.removeprefix('tolerances.')}-halved", jobs)
    return {"model": found["model"], "confirmed": found["verdict"] == "PASS", "recommended": best,
            "p_if_halved_at_truth": {k: found[k] for k in ("p_lockin", "ci_low", "ci_high", "runs", "verdict", "line", "run_dir",
                                                           "seconds")}}  # fmt: skip


def halving_line(payload: dict, screen: str) -> str:
    """The line of `tolerance sensitivity` that gives the recommended halving at the truth's fidelity."""
    t, model = payload["p_if_halved_at_truth"], payload["model"]
    return (f"  halving {payload['recommended']} (the largest drop at {screen} fidelity), at {model} fidelity: P = {t['p_lockin']:.3g},"
            f" one-sided bounds {t['ci_low']:.3g} .. {t['ci_high']:.3g} ({t['runs']:,} {model} runs, truth_samples auto; gate "
            f"{t['verdict']}) -> {t['run_dir']}")
