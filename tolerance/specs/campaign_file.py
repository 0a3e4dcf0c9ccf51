"""A campaign file: its `--set` overrides, its vehicle file (relative to it) and the campaign's
`set` applied to that vehicle. Reading only: the checks against the vehicle and the models
are tolerance.specs.support's and tolerance.models.campaigns' (load_campaign)."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.loading import Overrides, SpecError, build, flatten, override_pairs, read_yaml, set_path
from tolerance.specs.vehicle import VehicleConfig


def _apply_override(data: dict[str, Any], path: str, value: Any) -> None:
    """`--set` into the campaign; `tolerances.` and `set.` keys themselves contain dots."""
    head, _, rest = path.partition(".")
    if head not in ("tolerances", "set") or not rest:
        set_path(data, path, value)
        return
    group = data.setdefault(head, {})
    if not isinstance(group, dict):
        raise SpecError(f"--set {path}: `{head}` is a value, not a group of fields")
    if head == "set":
        group[rest] = value
        return
    matches = [k for k in group if rest == k or rest.startswith(f"{k}.")]
    key = max(matches, key=len) if matches else None
    if key is None and not isinstance(value, dict):
        raise SpecError(
            f"--set {path}: no tolerance `{rest}` to change; to add one give the whole rule, "
            f"e.g. --set 'tolerances.{rest}={{dist: normal, mean: 0, std: 1}}'"
        )
    if key is None or key == rest:
        group[rest] = value
    elif not isinstance(group[key], dict):
        raise SpecError(f"--set {path}: tolerance `{key}` is a value, not a group of fields")
    else:
        set_path(group[key], rest[len(key) + 1 :], value)


def _refuse_vehicle_fields(data: dict[str, Any], path: Path) -> None:
    """A vehicle's section given at the top of a campaign (`--set asymmetry.cn0=...` on a
    campaign command) is said as such, with the campaign's two ways to give it."""
    for key in data:
        if key not in CampaignSpec.model_fields and key in VehicleConfig.model_fields:
            field, value = next(iter(flatten(data[key], key).items()))
            shown = f"{field}={value}" if isinstance(value, (int, float)) else f"{field}=VALUE"
            raise SpecError(
                f"invalid campaign {path}: `{field}` is a field of the vehicle, not of the campaign: in a campaign, give it "
                f"one value with `set.{field}` (--set set.{shown}) or a distribution with `tolerances.{field}`"
            )


def is_campaign(data: dict[str, Any]) -> bool:
    """Whether a config file's contents are a campaign: it names its vehicle file or has
    tolerances, fields a vehicle config does not have."""
    return "vehicle" in data or "tolerances" in data


def vehicle_file(path: str | Path, campaign: CampaignSpec) -> Path:
    """The vehicle config file of the campaign read from `path` (`vehicle` is relative to it)."""
    vehicle_path = Path(campaign.vehicle).expanduser()
    return vehicle_path if vehicle_path.is_absolute() else Path(path).parent / vehicle_path


def _external_folder_resolved(path: Path, campaign: CampaignSpec) -> CampaignSpec:
    """The campaign with models.external's folder made absolute from the campaign file's."""
    external = campaign.models.external
    if external is None:
        return campaign
    models = campaign.models.model_copy(update={"external": external.located(path.parent)})
    return campaign.model_copy(update={"models": models})


def read_campaign(data: dict[str, Any], path: Path, overrides: Overrides | None = ()) -> tuple[CampaignSpec, VehicleConfig, Path]:
    """(campaign, its vehicle before the campaign's `set`, the vehicle file) of a campaign's
    contents `data` (not changed) as if read from `path`, `--set` overrides applied: its
    `vehicle` and models.external's folder are relative to path's folder, and messages name it."""
    data = copy.deepcopy(data)
    for path_value in override_pairs(overrides):
        _apply_override(data, *path_value)
    _refuse_vehicle_fields(data, path)
    campaign = _external_folder_resolved(path, build(CampaignSpec, data, f"campaign {path}"))
    vehicle_path = vehicle_file(path, campaign)
    return campaign, build(VehicleConfig, read_yaml(vehicle_path), f"vehicle config {vehicle_path}"), vehicle_path


def with_set(campaign: CampaignSpec, base: VehicleConfig, vehicle_path: Path) -> VehicleConfig:
    """The vehicle with the campaign's `set` applied (to the full dump, so that fields left at
    their defaults in the file can be set too)."""
    values = base.model_dump()
    for field, value in campaign.set.items():
        set_path(values, field, value)
    return build(VehicleConfig, values, f"vehicle config {vehicle_path} with the campaign's `set`")
