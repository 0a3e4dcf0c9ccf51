"""The design answers of a campaign as Python objects: the allocation of tolerance widths and
the sensitivity to each tolerance (`tolerance allocate`, `tolerance sensitivity`), at the
answer's fidelity; re-exported by tolerance.api, whose Campaign they take."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pandas as pd

    from tolerance.api import Campaign
    from tolerance.campaign.allocation import Allocation
    from tolerance.campaign.sensitivity import Sensitivity

__all__ = ["AllocationResult", "SensitivityResult", "allocate", "json_ready", "sensitivity"]


@dataclass(frozen=True)
class AllocationResult:
    """`found` the allocation (tolerance.campaign.allocation.Allocation: scale, estimate, curve,
    ...), `model` the model it ran, `out` where its files went (None: not written)."""

    found: Allocation
    model: str
    campaign: str
    out: Path | None
    truth: dict | None = None  # the truth's answer (tolerance.confirm.allocate_at_truth), with its spec and paths

    @property
    def scale(self) -> float:
        return self.found.scale if self.truth is None else self.truth["scale"]

    @property
    def curve(self) -> pd.DataFrame:
        return self.found.curve

    def as_dict(self) -> dict:
        """What `allocate --json` prints (and report.json holds)."""
        f, e = self.found, self.found.estimate
        payload = {"campaign": self.campaign, "model": self.model, "scale": f.scale, "p_lockin": e.p, "ci_low": e.ci_low,
                "ci_high": e.ci_high, "cv": e.cv, "runs": f.runs, "confirmed": f.confirmed, "target": f.target,
                "confidence": f.confidence, "paths": f.paths, "tolerances": f.tolerances,
                "reference_scale": f.reference_scale, "history": f.history, "curve": f.curve.to_dict(orient="records"),
                "out": None if self.out is None else str(self.out), "traced_with": self.model}  # fmt: skip
        if self.truth is None:
            return payload
        from tolerance.confirm import truth_answer

        return truth_answer(payload, self.truth["spec"], f.paths, self.truth)


def allocate(campaign: Campaign, target: float, confidence: float = 0.95, scale: list[str] | None = None,
             model: str | None = None, out: str | Path | None = None, jobs: int = 1) -> AllocationResult:  # fmt: skip
    """Campaign.allocate."""
    from tolerance.campaign.allocation import allocate as allocation
    from tolerance.confirm import allocate_at_truth, answers_at_truth
    from tolerance.campaign.widths import default_paths
    from tolerance.report.publish import check_target

    target_dir = check_target(Path(out)) if out is not None else None
    chosen = model or campaign.spec.importance_model
    paths = list(scale or default_paths(campaign.spec))
    if answers_at_truth(campaign.spec, model):  # traced on the screen, s* confirmed by multi-fidelity runs
        folder = (target_dir or Path("runs") / f"{campaign.name}-allocation").parent
        name = f"{(target_dir or Path(f'{campaign.name}-allocation')).name}-truth"
        found, truth = allocate_at_truth(campaign.spec, campaign.vehicle, paths, target, confidence, folder / name, jobs)
        result = AllocationResult(found, campaign.spec.models.screen, campaign.name, target_dir, {**truth, "spec": campaign.spec})
    else:
        found = allocation(campaign.spec, campaign.vehicle, paths, target, confidence, chosen)
        result = AllocationResult(found, chosen, campaign.name, target_dir)
    if target_dir is not None:
        from tolerance.report.design_figures import allocation_curve
        from tolerance.report.publish import png_bytes, publish

        e = found.estimate
        figure = allocation_curve(found.curve, found.target, found.scale, e.p, e.ci_low, e.ci_high, found.confidence,
                                  found.reference_scale)  # fmt: skip
        publish(target_dir, {"allocation.png": png_bytes(figure), "curve.csv": found.curve.to_csv(index=False).encode()},
                json_ready(result.as_dict()))  # fmt: skip
    return result


@dataclass(frozen=True)
class SensitivityResult:
    """`found` the analysis (tolerance.campaign.sensitivity.Sensitivity: indices, halved, ...)."""

    found: Sensitivity
    model: str
    campaign: str
    out: Path | None
    truth: dict | None = None  # the recommended halving at the truth's fidelity (tolerance.confirm.halving_at_truth)

    @property
    def indices(self) -> pd.DataFrame:
        return self.found.indices

    @property
    def halved(self) -> pd.DataFrame:
        return self.found.halved

    def as_dict(self) -> dict:
        """What `sensitivity --json` prints: per tolerance its indices and P(lock-in) halved."""
        f, tolerances = self.found, {}
        for row in f.halved.itertuples():
            part = f.indices[f.indices["tolerance"] == row.tolerance].set_index("output")
            tolerances[row.tolerance] = {
                **{k: part[k].to_dict() for k in ("first_order", "first_order_conf", "total", "total_conf")},
                "p_if_halved": row.p_if_halved, "p_if_halved_bounds": [row.ci_low, row.ci_high],
                "p_if_halved_ess": row.ess_events, "p_if_halved_by": row.how,
            }  # fmt: skip
        return {"campaign": self.campaign, "model": self.model, "p_lockin": f.p_lockin, "p_if_halved_from": f.source,
                "confidence": f.confidence, "runs": f.runs, "tolerances": tolerances, "indices_model": self.model,
                **(self.truth or {})}  # fmt: skip


def sensitivity(campaign: Campaign, base_samples: int = 32768, model: str | None = None,
                out: str | Path | None = None, jobs: int = 1) -> SensitivityResult:  # fmt: skip
    """Campaign.sensitivity; with `out`, the figure of the indices written there; the truth's
    run of the recommended halving in runs/<campaign>-sensitivity-truth (beside `out` when given)."""
    from tolerance.confirm import answers_at_truth, halving_at_truth
    from tolerance.campaign.sensitivity import sensitivity as analysis
    from tolerance.report.publish import check_target

    target_dir = check_target(Path(out)) if out is not None else None
    chosen = model or campaign.spec.importance_model
    found = analysis(campaign.spec, campaign.vehicle, base_samples, chosen)
    truth = None
    if answers_at_truth(campaign.spec, model):
        folder = (target_dir or Path("runs") / campaign.name).parent / f"{campaign.name}-sensitivity-truth"
        truth = halving_at_truth(campaign.spec, campaign.vehicle, found.halved, folder, jobs)
    result = SensitivityResult(found, chosen, campaign.name, target_dir, truth)
    if target_dir is not None:
        from tolerance.report.design_figures import sobol_indices
        from tolerance.report.publish import png_bytes, publish

        publish(target_dir, {"sensitivity.png": png_bytes(sobol_indices(result.indices))}, json_ready(result.as_dict()))
    return result


def json_ready(value):
    """Nested dicts and lists with NaN and inf as None (JSON has neither)."""
    import math

    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):  # numpy's floating types are floats too
        return None
    return value
