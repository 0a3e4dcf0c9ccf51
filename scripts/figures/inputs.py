"""The inputs the docs state, read from their sources whenever the script runs: the shipped
configs (every value, by its path), the specs' field defaults, and the paper's published figures
as the acceptance tests hold them (tests/acceptance/paper.py). A quoted config value or default
is then checked against the file it comes from, not exempted."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import yaml

from .figure import DERIVED, QUICK, Figure, flat

ROOT = Path(__file__).resolve().parents[2]


def _campaign_keys(spec: dict) -> dict[str, float]:
    """The short names the docs use for a campaign's widths and gate (beside every path)."""
    tolerances, models, gate = spec.get("tolerances", {}), spec.get("models", {}), spec.get("gate", {})
    out = {"samples": spec.get("samples", 0), "truth_samples": models.get("truth_samples", 0)}
    for key, path in (("cn0_std", "asymmetry.cn0"), ("cm0_std", "asymmetry.cm0")):
        if "std" in tolerances.get(path, {}):
            out[key] = tolerances[path]["std"]
    if "scale" in tolerances.get("asymmetry.cg_offset", {}).get("radius", {}):
        out["offset_scale"] = tolerances["asymmetry.cg_offset"]["radius"]["scale"]
    if gate:
        out |= {"threshold": gate["max_lockin_probability"], "confidence_pct": 100 * gate["confidence"]}
    return out


def config(name: str, path: str) -> Figure:
    """Every number of a shipped config, by its path (`tolerances_asymmetry_cn0_std`), and for a
    campaign the short names of its widths and gate."""

    def values(run):
        spec = yaml.safe_load((ROOT / path).read_text())
        return flat(spec) | (_campaign_keys(spec) if "tolerances" in spec else {})

    return Figure(f"config-{name}", f"none (the inputs of {path})", (), values, (DERIVED, QUICK))


def _defaults(run) -> dict[str, float]:
    """Every numeric field default of the vehicle and campaign specs, as `section_field`
    (`numerics_sixdof_step_s`, `models_max_truth_samples`, `campaign_chunk_size`)."""
    from pydantic import BaseModel

    from tolerance.specs.campaign import CampaignSpec
    from tolerance.specs.vehicle import VehicleConfig

    out: dict[str, float] = {}

    def walk(model: type[BaseModel], prefix: str, seen: set) -> None:
        for name, field in model.model_fields.items():
            kinds = [a for a in getattr(field.annotation, "__args__", ()) if isinstance(a, type)] or [field.annotation]
            nested = [k for k in kinds if isinstance(k, type) and issubclass(k, BaseModel) and k not in seen]
            for sub in nested:
                walk(sub, f"{name}" if not prefix else f"{prefix}_{name}", seen | {sub})
            default = field.get_default(call_default_factory=False)
            if isinstance(default, (int, float)) and not isinstance(default, bool) and default is not None:
                out.setdefault(f"{prefix or 'campaign'}_{name}" if prefix else f"campaign_{name}", float(default))

    walk(VehicleConfig, "", {VehicleConfig})
    vehicle = dict(out)
    out.clear()
    walk(CampaignSpec, "", {CampaignSpec})
    return vehicle | {k: v for k, v in out.items() if k not in vehicle}


def _paper(run) -> dict[str, float]:
    spec = importlib.util.spec_from_file_location("paper", ROOT / "tests" / "acceptance" / "paper.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return {name.lower(): float(value) for name, value in vars(module).items() if name.isupper()}


INPUT_FIGURES: list[Figure] = [
    *(config(path.stem.removesuffix("-tolerances"), f"configs/{path.name}") for path in sorted((ROOT / "configs").glob("*.yaml"))),
    Figure("defaults", "none (the specs' field defaults)", (), _defaults, (DERIVED, QUICK)),
    Figure("paper", "none (the 1969 paper's published figures, tests/acceptance/paper.py)", (), _paper, (DERIVED, QUICK)),
]
