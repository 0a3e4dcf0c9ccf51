"""What a campaign report reads from a run directory, checked: the manifest and its inputs,
the gate verdict, the probability tables, only the sample columns the report uses, and the
truth runs beside the screen when the run made them, each file verified against the manifest
(tolerance.campaign.integrity). Anything missing, unreadable or not as the run wrote it is a SpecError.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from tolerance.campaign import integrity, store
from tolerance.campaign import lockin_table as lt
from tolerance.gate import Verdict, evaluate
from tolerance.specs.campaign import SAMPLE_ID, CampaignSpec
from tolerance.specs.loading import SpecError
from tolerance.specs.methods import METHODS
from tolerance.specs.vehicle import VehicleConfig

OUTCOMES = (SAMPLE_ID, "roll_class", "delta_p_max_q_rad_s", "max_load_factor_g")
TRUTH_COLUMNS = ("roll_class", "delta_p_max_q_rad_s", "lockin_margin")  # of truth.parquet, each as <screen>_ and <truth>_
RUN_COLUMNS = ("stratum", "weight", "agree")  # of truth.parquet, as they are


@dataclass(frozen=True)
class RunData:
    run_dir: Path
    manifest: dict
    campaign: CampaignSpec
    vehicle: VehicleConfig
    verdict: Verdict
    tables: pd.DataFrame  # lockin.parquet
    samples: pd.DataFrame  # the columns of sample_columns() only, one row per vehicle
    truth: pd.DataFrame | None  # truth.parquet, columns screen_<x>, truth_<x>, stratum, weight, agree; None without truth runs

    @property
    def truth_model(self) -> str | None:
        """The model the campaign's probability is at when it ran truth runs, else None."""
        return (self.manifest.get("truth_lockin") or {}).get("model")

    @property
    def overall(self) -> pd.Series:
        """The screen's overall row of lockin.parquet."""
        return lt.select(self.tables, lt.OVERALL, self.campaign.models.screen).iloc[0]

    @property
    def truth_overall(self) -> pd.Series | None:
        """The truth's overall row of lockin.parquet (every event at its fidelity), or None."""
        return None if self.truth_model is None else lt.select(self.tables, lt.OVERALL, self.truth_model).iloc[0]

    @property
    def strata(self) -> pd.DataFrame | None:
        """The per-stratum rows of lockin.parquet in stratum order (`bin`), or None."""
        return None if self.truth_model is None else lt.select(self.tables, lt.STRATA, self.truth_model).sort_values("bin")


def sample_columns(campaign: CampaignSpec) -> list[str]:
    """The outcome columns, every limit's column and the perturbed fields (to re-fly samples)."""
    return list(dict.fromkeys([*OUTCOMES, *campaign.limits, *campaign.perturbed_fields]))


def _read(run_dir: Path, manifest: dict, name: str, columns: list[str] | None) -> pd.DataFrame:
    """The named columns (all when None) of a file of the run, verified against its manifest."""
    return integrity.read_table(run_dir, manifest, name, columns)


def is_weighted(manifest: dict) -> bool:
    """Whether the run's samples carry importance weights (its method's `weighted`: importance sampling)."""
    method = METHODS.get((manifest.get("lockin") or {}).get("method"))
    return method is not None and method.weighted


def load_run(run_dir: Path, checked: integrity.CheckedRun | None = None) -> RunData:
    """The run in run_dir (plain draws: a run of weighted samples is tolerance.report.weighted's);
    `checked`: integrity.checked_run's answer when already had."""
    run_dir = Path(run_dir)
    checked = checked or integrity.checked_run(run_dir)  # complete, every file as the run wrote it, lockin.parquet consistent
    verdict = evaluate(run_dir, checked=checked)
    manifest = checked.manifest
    campaign, vehicle = store.run_inputs(manifest)
    tables = checked.tables
    samples = _read(run_dir, manifest, store.SAMPLES, sample_columns(campaign))
    if len(samples) != campaign.samples:
        raise SpecError(f"{run_dir / store.SAMPLES} has {len(samples):,} rows but the campaign has {campaign.samples:,} samples")
    truth = None
    if manifest.get("truth_lockin"):
        prefixes = {"screen": campaign.models.screen, "truth": manifest["truth_lockin"]["model"]}
        columns = {f"{model}_{c}": f"{role}_{c}" for role, model in prefixes.items() for c in TRUTH_COLUMNS}
        if store.TRUTH not in manifest["files"]:
            raise SpecError(f"{run_dir / store.MANIFEST} has truth runs but does not list {store.TRUTH}: it is damaged")
        truth = _read(run_dir, manifest, store.TRUTH, [*columns, *RUN_COLUMNS]).rename(columns=columns)
        if len(truth) != manifest["truth_lockin"]["runs"]:
            raise SpecError(f"{run_dir / store.TRUTH} has {len(truth):,} rows where the manifest has "
                            f"{manifest['truth_lockin']['runs']:,} truth runs; it is not this run's")  # fmt: skip
    return RunData(run_dir, manifest, campaign, vehicle, verdict, tables, samples, truth)
