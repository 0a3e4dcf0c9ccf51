"""The runs of the design `importance` (tolerance.campaign.importance_design): the importance
sampler's levels and final stage (tolerance.campaign.rare_event) in this process, the model on
all cores; samples.parquet with every run's stage and weight, proposal.json."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

from tolerance.campaign import lockin_table as lt
from tolerance.campaign import store
from tolerance.campaign.rare_event import importance_lockin
from tolerance.campaign.runner import Execution, invocation
from tolerance.campaign.weighted import Estimate
from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.vehicle import VehicleConfig


def run(campaign: CampaignSpec, vehicle: VehicleConfig, run_dir: Path, how: Execution, method: str) -> tuple[pd.DataFrame, dict]:
    """`method: importance`: the importance-sampling phase in place of the chunks and the truth
    phase (in one process, the model on all cores), on the screen or the truth model
    (`importance.model`); every run with its stage and weight, the proposal and the levels, and
    the weighted estimate as the overall row of lockin.parquet: (its rows, the manifest's blocks)."""
    model = campaign.importance_model
    if campaign.models.truth_model is not None and model != campaign.models.truth_model:
        print(f"tolerance run: note: method importance runs {model!r} only; the truth model {campaign.models.truth!r} "
              "is not run (importance.model: truth samples it instead)", file=sys.stderr)  # fmt: skip
    with how.phases.phase("physics_s", f"importance sampling ({model})") as note:
        result = importance_lockin(campaign, vehicle, model)
        note["detail"] = f"{result.runs:,} runs"
    e = result.estimate
    with how.phases.phase("writing_s", "writing"):
        store.write_parquet(result.samples, run_dir / store.SAMPLES)
        store.write_json({"proposal": result.proposal.as_dict(), "levels": result.levels.to_dict(orient="records"),
                          "diagnostics": result.diagnostics.as_dict()}, run_dir / store.PROPOSAL)  # fmt: skip
    fidelity = "truth" if model == campaign.models.truth else "screen"
    seconds = how.phases.seconds
    block = dict(
        files=[store.SAMPLES, store.LOCKIN, store.PROPOSAL],
        lockin={"model": model, "fidelity": fidelity, "n": e.n, "n_lockin": e.n_events, "p_lockin": e.p, "ci_low": e.ci_low,
                "ci_high": e.ci_high, "method": method, "model_runs": result.runs,
                "cv": e.cv if np.isfinite(e.cv) else None, "variance": e.variance, "defensive": campaign.importance.defensive,
                "ess_events": e.ess_events, "converged": result.converged,
                "diagnostics": result.diagnostics.as_dict()},  # fmt: skip
        truth_lockin=None,
        truth_agreement=None,
        **invocation(how, {"sampling_s": 0.0, "physics_s": seconds["physics_s"], "writing_s": seconds["writing_s"],
                            "truth_s": 0.0}, result.runs, seconds["physics_s"]),  # fmt: skip
    )
    return importance_row(model, method, e, campaign.importance.defensive), block


def importance_row(model: str, method: str, e: Estimate, defensive: float) -> pd.DataFrame:
    """lockin.parquet of an importance-sampled run: the weighted estimate `e` of `model`'s
    lock-in as its one overall row (lockin_table's kind importance)."""
    overall = {"table": lt.OVERALL, "bin": 0, "model": model, "method": method, "n": e.n, "truth_runs": 0,
               **{k: getattr(e, k) for k in ("n_events", "p", "ci_low", "ci_high", "cv", "variance", "ess_events")},
               "defensive": defensive}  # fmt: skip
    overall |= {"n_lockin": overall.pop("n_events"), "p_lockin": overall.pop("p")}
    return lt.rows("importance", pd.DataFrame([overall]))
