"""The design `importance`: adaptive importance sampling of lock-in (cross-entropy levels, then
the final weighted estimate: tolerance.campaign.importance, rare_event) on the screen's or the
truth's model (`importance.model`), in one process, the model on all cores. Its one estimate
is gated at the fidelity of the model it sampled, and only when its trust checks pass
(tolerance.campaign.trust): an untrusted run is neither a PASS nor a FAIL."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from tolerance.campaign import integrity, store
from tolerance.campaign import lockin_table as lt
from tolerance.campaign import multifidelity as mf
from tolerance.campaign.designs import ProbabilityResult, bound_from
from tolerance.campaign.weighted import weighted_bounds
from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.loading import SpecError
from tolerance.specs.methods import IMPORTANCE, ImportanceMethod
from tolerance.specs.vehicle import VehicleConfig

NAME = IMPORTANCE


class Importance(ImportanceMethod):
    """The design `importance` (tolerance.campaign.designs.Design), its facts ImportanceMethod's."""

    name = NAME

    def plan_line(self, plan: dict) -> str:
        return f"  method importance: adaptive importance sampling of {plan['sampled_model']}"

    def estimate(self, campaign: CampaignSpec, vehicle: VehicleConfig, todo: list[tuple[int, int]], truth_runs: int,
                 calibration) -> dict[str, float]:  # fmt: skip
        """Every level's runs and the final ones at most, a call of the model per level."""
        runs = self.held_runs(campaign)  # at most
        return {"importance sampling (at most)": calibration.model_runs(self.sampled_model(campaign), runs,
                                                                         campaign.importance.max_levels + 1)}  # fmt: skip

    def run(self, campaign: CampaignSpec, vehicle: VehicleConfig, run_dir: Path, manifest: dict, how) -> ProbabilityResult:
        from tolerance.campaign.importance_run import run  # the run's machinery: not the gate's to import

        rows, block = run(campaign, vehicle, run_dir, how, self.name)
        result = _estimate(rows, block["lockin"], campaign.gate.confidence, run_dir / store.LOCKIN)
        return ProbabilityResult(**{**result.__dict__, "rows": rows, "manifest": block})

    def read(self, checked: integrity.CheckedRun, run_dir: Path, screen: str, fidelity: str | None, confidence: float,
             threshold: float, max_disagreement: float) -> ProbabilityResult:  # fmt: skip
        """Its one estimate, at the fidelity of the model it sampled; refused when untrusted."""
        lock = checked.manifest.get("lockin") or {}
        if fidelity not in (None, lock.get("fidelity")):
            raise SpecError(f"{run_dir}: the importance-sampled run has only its {lock.get('fidelity')} estimate; drop --fidelity {fidelity}")
        if lock.get("converged") is not True:
            failed = ((lock.get("diagnostics") or {}).get("failed")) or ["the manifest's lockin.converged is not true"]
            raise SpecError(
                f"{run_dir}: the importance-sampled estimate cannot be trusted (converged: false), so it is neither a PASS nor a "
                f"FAIL. Failed: {'; '.join(failed)}. Its bound ({lock.get('ci_high')!r} from {lock.get('model_runs')} model runs) "
                "may cover far less often than it says. Run it again with more runs per level (importance.runs_per_level), "
                "more levels (importance.max_levels) or more final runs (importance.final_runs), or with plain Monte Carlo "
                "(method: monte_carlo; about 3/P samples to see P at all) (docs/decisions.md, 'Rare events')"
            )
        return _estimate(checked.tables, lock, confidence, Path(run_dir) / store.LOCKIN)


DESIGN = Importance()


def _estimate(tables: pd.DataFrame, lock: dict, confidence: float, path: Path) -> ProbabilityResult:
    """The weighted estimate from lockin.parquet's overall row, its bounds at any confidence."""
    gated = _importance(tables, lock.get("model"), confidence, path)
    bound = bound_from(lambda at: _importance(tables, lock.get("model"), at, path), confidence, gated)

    basis = f"{gated['runs']:,} importance-sampled {gated['model']} runs of the final stage, method {gated['method']}"
    return ProbabilityResult(gated["method"], gated["model"], lock.get("fidelity"), gated["runs"], gated["n_lockin"],
                             gated["p_lockin"], gated["runs"], bound, basis=basis)  # fmt: skip


def _importance(tables: pd.DataFrame, model: str, confidence: float, path: Path) -> dict:
    """The weighted estimate of an importance-sampled run (tolerance.campaign.weighted), its
    bound recomputed at `confidence` from lockin.parquet's overall row."""
    lt.check_file(tables, path, ("variance", "defensive"), "importance-sampling ")
    rows = lt.select(tables, lt.OVERALL, model)
    if len(rows) != 1 or int(rows["n"].iloc[0]) < 1:
        raise SpecError(f"{path} has no usable overall row of the importance-sampled {model!r} (one row, n >= 1)")
    row = rows.iloc[0]
    low, high = weighted_bounds(row["p_lockin"], row["variance"], row["n"], confidence, row["defensive"])
    return {"model": model, "method": NAME, "runs": int(row["n"]), "n_lockin": int(row["n_lockin"]),
            "p_lockin": float(row["p_lockin"]), "ci_low": low, "ci_high": high,
            "effective_sample_size": float(mf.effective_sample_size(row["p_lockin"], high, confidence))}  # fmt: skip
