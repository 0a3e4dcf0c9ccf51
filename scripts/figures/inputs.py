"""The inputs the docs state, read from their sources whenever the script runs: the shipped
configs (every value, by its path), the specs' field defaults, and the paper's published figures
as the acceptance tests hold them (tests/acceptance/paper.py). A quoted config value or default
is then checked against the file it comes from, not exempted."""

from __future__ import annotations

import ast
import importlib.util
import math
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
    both = vehicle | {k: v for k, v in out.items() if k not in vehicle}
    return both | {f"{k[:-2]}_ms": 1000 * v for k, v in both.items() if k.endswith("_step_s")}  # steps as the docs give them


def _paper(run) -> dict[str, float]:
    spec = importlib.util.spec_from_file_location("paper", ROOT / "tests" / "acceptance" / "paper.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    got = {name.lower(): float(value) for name, value in vars(module).items() if name.isupper()}
    return got | {"sixdof_over_analytical": got["cn0_critical_sixdof"] / got["cn0_critical"] - 1,
                  "cm0_critical_magnitude": abs(got["cm0_critical"]), "cm0_critical_sixdof_magnitude": abs(got["cm0_critical_sixdof"])}


def _constants(run) -> dict[str, float]:
    """Every upper-case number the package's modules assign at their top level (refusal limits,
    seed blocks, shares chosen by measurement), as `module_name` (`campaign_crossing_sigma`),
    read from the source (nothing imported: an optional extra's module too); a `_STEP_S` one
    also in ms, a `LOG_` one also as the chance it stands for (`campaign_crossing_chance`)."""
    out, known = {}, {}  # known: every constant so far by name, for one made of another module's (imported)
    paths = sorted((ROOT / "tolerance").rglob("*.py"))
    stems = [p.stem for p in paths]
    for path in paths:  # a module by its name, by its package and name where two share one
        module = path.stem if stems.count(path.stem) == 1 else f"{path.parent.name}_{path.stem}"
        found = {}
        for node in ast.parse(path.read_text()).body:
            target = node.targets[0] if isinstance(node, ast.Assign) and len(node.targets) == 1 else getattr(node, "target", None)
            if not (isinstance(target, ast.Name) and target.id.isupper() and getattr(node, "value", None)):
                continue
            try:
                value = eval(compile(ast.Expression(node.value), str(path), "eval"), {"math": math, "__builtins__": {}}, known | found)  # noqa: S307
            except Exception:  # noqa: BLE001 (not a number made of numbers: a name, a call, a table)
                continue
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                found[target.id] = known[target.id] = value
                out[f"{module}_{target.id.lower()}"] = float(value)
                if target.id.endswith("STEP_S"):
                    out[f"{module}_{target.id.lower()[:-2]}_ms"] = 1000.0 * value
                if target.id.startswith("LOG_"):
                    out[f"{module}_{target.id.lower()[4:]}_chance"] = math.exp(value)
    return out


INPUT_FIGURES: list[Figure] = [
    *(config(path.stem.removesuffix("-tolerances"), f"configs/{path.name}") for path in sorted((ROOT / "configs").glob("*.yaml"))),
    Figure("defaults", "none (the specs' field defaults)", (), _defaults, (DERIVED, QUICK)),
    Figure("constants", "none (the named constants of the specs and the campaign layer)", (), _constants, (DERIVED, QUICK)),
    Figure("paper", "none (the 1969 paper's published figures, tests/acceptance/paper.py)", (), _paper, (DERIVED, QUICK)),
]
