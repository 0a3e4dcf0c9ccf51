"""A campaign loaded and checked against its vehicle and the models: the screen and truth
registered (tolerance.models.registry), every sampled field one the answer's model represents
(tolerance.models.represented), and the campaign's own checks (tolerance.specs.support).
The checks that need the machine (memory, --jobs, the run directory) are the run's
(tolerance.campaign.preflight)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from tolerance.models.registry import model_names
from tolerance.models.represented import check_campaign
from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.campaign_file import read_campaign, with_set
from tolerance.specs.loading import Overrides, SpecError, did_you_mean, read_yaml
from tolerance.specs.support import check_set, field_notes, inertia_notes, warn_crossings
from tolerance.specs.vehicle import VehicleConfig


def load_campaign(path: str | Path, overrides: Overrides | None = ()) -> tuple[CampaignSpec, VehicleConfig]:
    """Read a campaign file and its vehicle; apply `--set` overrides, then the campaign's `set`.

    Parameters
    ----------
    path : campaign YAML file.
    overrides : 'dotted.path=value' strings into the campaign, e.g. 'samples=1000',
        'tolerances.asymmetry.cn0.std=0.0002', 'set.entry.roll_rate_rad_s=13', or a mapping
        {dotted path: value} (tolerance.specs.loading.override_pairs).

    Returns
    -------
    (campaign, vehicle) : the vehicle with the campaign's `set` applied, checked against the
        campaign by `check_against_vehicle` (here, once: a run does not check them again).
        Raises SpecError naming the field otherwise.
    """
    return resolve_campaign(read_yaml(path), Path(path), overrides)


def resolve_campaign(data: dict[str, Any], path: Path, overrides: Overrides | None = ()) -> tuple[CampaignSpec, VehicleConfig]:
    """load_campaign of a campaign's contents `data` (not changed) as if read from `path`: its
    `vehicle` and models.external's folder are relative to path's folder, and messages name it."""
    campaign, base, vehicle_path = read_campaign(data, path, overrides)
    check_set(campaign, base)
    vehicle = with_set(campaign, base, vehicle_path)
    check_against_vehicle(campaign, vehicle)
    return campaign, vehicle


def check_against_vehicle(campaign: CampaignSpec, vehicle: VehicleConfig) -> None:
    """Raise SpecError naming the campaign path when a model is not registered, a tolerance path
    is not a per-vehicle numeric field of `vehicle` (the campaign's `set` applied to it;
    tolerance.specs.support), or one the answer's model does not represent
    (tolerance.models.represented.check_campaign); a tolerance that can cross its field's
    constraint with a negligible probability is a warning. Done once for each campaign built:
    by load_campaign, or by whatever builds one (a design point, a scaled allocation, a
    confirmation); the run trusts it (tolerance.campaign.preflight)."""
    _check_models(campaign)
    notes = field_notes(campaign, vehicle)
    check_campaign(campaign, vehicle)  # no field its answer's model would leave out
    warn_crossings(notes + inertia_notes(campaign, vehicle))


def _check_models(campaign: CampaignSpec) -> None:
    """The screen and truth are registered models."""
    names = model_names()
    for field in ("screen", "truth"):
        name = getattr(campaign.models, field)
        if name is not None and name not in names:
            hint = did_you_mean(name, names, n=1)
            raise SpecError(f"`models.{field}`: unknown model {name!r}{hint}; choose one of: {', '.join(names)}")
