"""Robust design: the campaign's probabilities over a grid of nominal design values.

A design variable is a per-vehicle numeric field of the vehicle config (its dotted path, as
`--set` takes it: `entry.roll_rate_rad_s`, `aero.table.0.cl0`, `aero.scale.cma`). At a design
point the field takes the point's value as its nominal; when the campaign tolerances that
field, its distribution rides on the nominal (`relocated`): a normal's or truncnormal's mean
and bounds, a uniform's ends and a fixed value move by the change of nominal, a lognormal's
median is the new nominal (its sigma, a relative width, stays). A variable may carry *ties*:
other fields set to a multiple of it at every point (a deliberate in-plane c.g. offset with the
yaw trim that matches it, `asymmetry.cn0` tied to `asymmetry.cg_offset_y_ft`).

Every point is the campaign itself, run by tolerance.campaign.runner with the same seed, so
every point flies the same sampled uniforms (common random numbers): the difference between two
points is then a difference of paired outcomes of the same vehicles, far more precise than the
points' own bounds. `paired_difference` bounds it from the discordant pairs alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tolerance.campaign.tables import clopper_pearson
from tolerance.models.campaigns import check_against_vehicle
from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.fields import check_per_vehicle
from tolerance.specs.loading import SpecError, build, get_path, set_path
from tolerance.specs.vehicle import VehicleConfig, field_limits

__all__ = ["Variable", "check_range", "grid", "location", "moved_rules", "nominal_values", "paired_difference", "parse_variable", "point_spec",
           "relocated"]  # fmt: skip

MAX_GRID_VARIABLES = 2
# the parameter of each rule that is its location (a uniform's is the midpoint of its ends)
LOCATION_FIELDS = {"fixed": "value", "normal": "mean", "truncnormal": "mean", "lognormal": "median"}


@dataclass(frozen=True)
class Variable:
    """A design variable: the field `path` from `low` to `high` (the field's unit), and the
    fields tied to it (path -> factor: that field = factor x this one at every point)."""

    path: str
    low: float
    high: float
    ties: dict[str, float] = field(default_factory=dict)


def parse_variable(text: str, ties: list[str] | tuple[str, ...] = ()) -> Variable:
    """`PATH=LOW:HIGH` (and ties `FIELD=FACTOR*PATH`) into a Variable; SpecError naming the option."""
    path, sep, span = text.partition("=")
    low, colon, high = span.partition(":")
    try:
        bounds = float(low), float(high)
    except ValueError:
        bounds = None
    if not sep or not colon or bounds is None or not path.strip():
        raise SpecError(f"--vary {text!r}: expected PATH=LOW:HIGH, e.g. --vary entry.roll_rate_rad_s=5:60")
    if not all(math.isfinite(b) for b in bounds) or bounds[0] >= bounds[1]:
        raise SpecError(f"--vary {text!r}: LOW and HIGH must be finite numbers with LOW < HIGH")
    path = path.strip()
    tied: dict[str, float] = {}
    for tie in ties:
        target, sep, rhs = tie.partition("=")
        factor, star, source = rhs.partition("*")
        if source.strip() != path:
            continue
        try:
            tied[target.strip()] = float(factor)
        except ValueError:
            raise SpecError(f"--tie {tie!r}: expected FIELD=FACTOR*{path}, e.g. --tie asymmetry.cn0=0.25*{path}") from None
        if not sep or not star or not math.isfinite(tied[target.strip()]):
            raise SpecError(f"--tie {tie!r}: expected FIELD=FACTOR*{path} with a finite FACTOR")
    return Variable(path, *bounds, tied)


def grid(variables: list[Variable], points: int) -> list[dict[str, float]]:
    """The design points: `points` evenly spaced values of one variable, or the `points` x
    `points` grid of two (row-major, the first variable slowest); each point maps every
    variable's path to its value."""
    if not 1 <= len(variables) <= MAX_GRID_VARIABLES:
        raise SpecError(f"--vary: a grid takes 1 or {MAX_GRID_VARIABLES} variables, got {len(variables)}")
    if points < 2:
        raise SpecError(f"--points must be at least 2, got {points}")
    axes = [np.linspace(v.low, v.high, points) for v in variables]
    mesh = np.meshgrid(*axes, indexing="ij")
    return [{v.path: float(m.flat[i]) for v, m in zip(variables, mesh)} for i in range(mesh[0].size)]


def check_range(vehicle: VehicleConfig, variable: Variable) -> None:
    """SpecError unless `variable` (and its ties over its range) names a per-vehicle numeric field
    and stays inside that field's range, naming the limit it leaves."""
    for path, factor in {variable.path: 1.0, **variable.ties}.items():
        check_per_vehicle(vehicle, path)
        low, low_in, high, high_in = field_limits(vehicle, path)
        for end in sorted((factor * variable.low, factor * variable.high)):
            below = end < low or (end == low and not low_in)
            above = end > high or (end == high and not high_in)
            if below or above:
                limit = f"{'>=' if low_in else '>'} {low:g}" if below else f"{'<=' if high_in else '<'} {high:g}"
                raise SpecError(
                    f"--vary {variable.path}={variable.low:g}:{variable.high:g}: `{path}` would be {end:g}, "
                    f"outside its range (it must be {limit}); narrow the range"
                )


def location(rule: dict[str, Any]) -> float | None:
    """The nominal a tolerance rule (JSON dump) is placed at, the value `relocated` moves; None
    when it has none (a Rayleigh magnitude, a polar offset)."""
    if rule["dist"] == "uniform":
        return 0.5 * (rule["low"] + rule["high"])
    name = LOCATION_FIELDS.get(rule["dist"])
    return None if name is None else float(rule[name])


def relocated(rule: dict[str, Any], nominal: float, path: str) -> dict[str, Any]:
    """A tolerance rule (its JSON dump) moved so that its location is `nominal`, its width and
    its truncation relative to the location unchanged (module note); SpecError for a rule with
    no location (a Rayleigh magnitude, a polar offset)."""
    old, name = location(rule), rule["dist"]
    if old is None:
        raise SpecError(
            f"--vary {path}: its `{name}` tolerance has no location to move with the nominal; vary a field whose "
            "tolerance is normal, truncnormal, uniform, lognormal or fixed"
        )
    if name == "lognormal":
        if nominal <= 0:
            raise SpecError(f"--vary {path}: a lognormal tolerance needs a positive nominal, got {nominal:g}")
        return {**rule, "median": nominal}
    moved = {**rule, **{k: rule[k] + nominal - old for k in ("low", "high") if k in rule}}
    return {**moved, LOCATION_FIELDS[name]: nominal} if name in LOCATION_FIELDS else moved


def _tolerance_key(campaign: CampaignSpec, path: str) -> str | None:
    """The tolerance that sets `path`: a scalar one keyed by it, or a polar one over it."""
    if path in campaign.tolerances:
        return path
    for key, dist in campaign.tolerances.items():
        if dist.dist == "polar" and path in (f"{key}_y_ft", f"{key}_z_ft"):
            return key
    return None


def moved_rules(campaign: CampaignSpec, variables: list[Variable]) -> list[str]:
    """One line per toleranced variable or tie, saying how its distribution rides on the nominal."""
    out = []
    for v in variables:
        for path in (v.path, *v.ties):
            key = _tolerance_key(campaign, path)
            if key == path:
                rule = campaign.tolerances[key]
                how = "its median is the nominal, its sigma stays" if rule.dist == "lognormal" else (
                    "it moves with the nominal, its width and bounds relative to the nominal unchanged")
                out.append(f"{path}: a {rule.dist} tolerance; {how}")
    return out


def nominal_values(campaign: CampaignSpec, vehicle: VehicleConfig, variables: list[Variable]) -> dict[str, float]:
    """The baseline design's value of each variable: its tolerance's location, else the vehicle's."""
    values = {}
    for v in variables:
        key = _tolerance_key(campaign, v.path)
        at = location(campaign.tolerances[key].model_dump(mode="json")) if key == v.path else None
        values[v.path] = float(get_path(vehicle.model_dump(), v.path)) if at is None else at
    return values


def point_spec(campaign: CampaignSpec, vehicle: VehicleConfig, values: dict[str, float],
               variables: list[Variable], name: str) -> tuple[CampaignSpec, VehicleConfig]:  # fmt: skip
    """(campaign, vehicle) of one design point: each variable (and its ties) at its value as the
    nominal, toleranced fields' distributions relocated; the campaign named `name`, its `set`
    recording the values (so its config hash is the point's). SpecError naming the field when a
    value leaves the field's range or a rule cannot move."""
    settings = dict(values)
    for v in variables:
        settings |= {target: factor * values[v.path] for target, factor in v.ties.items()}
    data = campaign.model_dump(mode="json")
    dumped = vehicle.model_dump()
    for path, value in settings.items():
        check_per_vehicle(vehicle, path)
        key = _tolerance_key(campaign, path)
        if key is not None and key != path:
            raise SpecError(
                f"--vary {path}: the polar tolerance `{key}` sets this field in every sample (its nominal is the "
                "origin); vary a scalar field, or write the offset as two scalar tolerances"
            )
        if key is not None:
            data["tolerances"][key] = relocated(data["tolerances"][key], value, path)
        data["set"][path] = value
        set_path(dumped, path, value)
    data["name"] = name
    where = ", ".join(f"{p} = {v:g}" for p, v in settings.items())
    point = build(CampaignSpec, data, f"campaign {campaign.name!r} at the design point {where}")
    at = build(VehicleConfig, dumped, f"vehicle config at the design point {where}")
    check_against_vehicle(point, at)
    return point, at


def paired_difference(a: np.ndarray, b: np.ndarray, confidence: float) -> tuple[float, float, float]:
    """P(A) - P(B) of paired events (the same vehicles at two design points), with bounds.

    With n10 vehicles where only A happens and n01 where only B does, of n, the difference is
    (n10 - n01)/n. Each of p10, p01 gets its exact one-sided Clopper-Pearson bounds at
    1 - (1 - C)/2, and low = p10_low - p01_high, high = p10_high - p01_low: by the union bound
    each is a one-sided bound at C, whatever the dependence between the two counts. Only the
    discordant pairs enter, which is why common random numbers make it narrow.

    Parameters
    ----------
    a, b : bool ndarray, shape (n,): the event at each point, the same vehicles in the same order.
    confidence : C in (0, 1), of each one-sided bound.

    Returns
    -------
    (difference, low, high) : floats in [-1, 1].
    """
    a, b = np.asarray(a, dtype=bool), np.asarray(b, dtype=bool)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError("paired_difference needs two 1-D event arrays over the same vehicles")
    n = a.size
    n10, n01 = int(np.count_nonzero(a & ~b)), int(np.count_nonzero(b & ~a))
    half = 1 - (1 - confidence) / 2
    low10, high10 = clopper_pearson(n10, n, half)
    low01, high01 = clopper_pearson(n01, n, half)
    return (n10 - n01) / n, low10 - high01, high10 - low01
