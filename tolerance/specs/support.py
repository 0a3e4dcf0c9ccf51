"""The campaign's own checks against its vehicle (no model involved): every `set` and tolerance
path a numeric field that takes a per-vehicle value (tolerance.specs.fields), and every
tolerance within its field's constraints but for a stated, negligible probability (the
distribution's own log-tails). The models' checks (registered names, represented fields) sit
above, in tolerance.models.campaigns."""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.distributions import Fixed
from tolerance.specs.fields import check_per_vehicle
from tolerance.specs.loading import SpecError, did_you_mean
from tolerance.specs.vehicle import VehicleConfig, field_limits, numeric_fields


def _missing(where: str, path: str, vehicle: VehicleConfig, fields: dict) -> SpecError:
    hint = did_you_mean(path, list(fields))
    return SpecError(f"`{where}`: `{path}` is not a numeric field of vehicle {vehicle.name!r}{hint}")


def check_set(campaign: CampaignSpec, vehicle: VehicleConfig) -> None:
    """SpecError naming the path when a `set` path is not a numeric field of `vehicle` (before
    the `set` is applied to it)."""
    fields = numeric_fields(vehicle)
    for path in campaign.set:
        if path not in fields:
            raise _missing(f"set.{path}", path, vehicle, fields)


def field_notes(campaign: CampaignSpec, vehicle: VehicleConfig) -> list[str]:
    """SpecError naming the campaign path when a tolerance path is not a numeric field of
    `vehicle` or is a field that takes no per-vehicle value, or a tolerance crosses its
    field's constraint too often; else the notes of the crossings that are stated
    (`warn_crossings`). Table and correlation paths refer to tolerances (checked by
    CampaignSpec), so they are covered by the tolerance check; `set` paths are check_set's."""
    fields = numeric_fields(vehicle)

    def missing(where: str, path: str) -> SpecError:
        return _missing(where, path, vehicle, fields)

    notes = []
    for key, dist in campaign.tolerances.items():
        for field, values in dist.field_distributions(key):
            if field not in fields:
                raise missing(f"tolerances.{key}", field)
            try:
                check_per_vehicle(vehicle, field)
            except SpecError as exc:
                raise SpecError(f"`tolerances.{key}`: {exc}") from None
            if values is not None:
                notes.append(check_support(key, values, field_limits(vehicle, field)))
    return [note for note in notes if note]


def warn_crossings(notes: list[str]) -> None:
    """One warning, from one place, of every stated crossing: shown once however often the
    campaign is checked."""
    if notes:
        warnings.warn("tolerances that can cross a constraint (probability per sample; a sample that does is "
                      "refused when drawn): " + "; ".join(notes), SupportWarning, stacklevel=1)  # fmt: skip


# A tolerance that can cross a field's constraint is accepted, with a warning that states the
# probability, when that takes more than this many standard deviations (normal scores) of its
# distributions; the samples that do cross are refused when the batch is made (make_batch).
CROSSING_SIGMA = 8.0
LOG_CROSSING = math.log(0.5 * math.erfc(CROSSING_SIGMA / math.sqrt(2.0)))  # ln P(Z > 8) = ln(6.2e-16)
# Below this probability per sample a crossing goes unmentioned: a campaign of 10^12 samples
# would draw one in fewer than 1 of 10^8 such campaigns (a sample that does is still refused).
LOG_UNMENTIONED = math.log(1e-20)


class SupportWarning(UserWarning):
    """A tolerance can cross a constraint of its field, with a stated, negligible probability."""


def _crossing(where: str, what: str, log_p: float, bound: bool = False) -> str | None:
    """Refuse a constraint crossed with a probability above e^LOG_CROSSING; else, when it can be
    crossed with a probability above e^LOG_UNMENTIONED, the note for the warning: what, and the
    probability (or a bound on it)."""
    if math.isnan(log_p):  # a tail its distribution's functions do not resolve: nothing to state it by
        raise SpecError(f"`{where}`: the probability of {what} cannot be computed for these parameters (not a number); "
                        "state the tolerance with parameters of ordinary size, or another distribution")  # fmt: skip
    if log_p <= LOG_UNMENTIONED:  # -inf too: never crossed
        return None
    exponent = log_p / math.log(10.0)
    text = ("at most " if bound else "") + f"{10 ** (exponent - math.floor(exponent)):.1f}e{math.floor(exponent)}"
    if log_p > LOG_CROSSING:
        raise SpecError(
            f"`{where}`: {what} with probability {text}, more than the {math.exp(LOG_CROSSING):.1g} "
            f"({CROSSING_SIGMA:g} sigma) accepted; use a narrower tolerance, or a lognormal, truncnormal or uniform within the range"
        )
    return f"{what}: {text}"


def check_support(key: str, dist: Any, limits: tuple[float, bool, float, bool]) -> str | None:
    """The values the distribution takes must satisfy the field's own constraints, but for a
    share of at most e^LOG_CROSSING (then the note of `_crossing`)."""
    low, low_in, high, high_in = limits
    lo, lo_taken, hi, hi_taken = dist.support()
    if lo < low or (lo == low and lo_taken and not low_in) or hi > high or (hi == high and hi_taken and not high_in):
        allowed = f"{'[' if low_in else '('}{low}, {high}{']' if high_in else ')'}"
        log_p = np.logaddexp(dist.log_beyond(low, above=False) if lo <= low else -math.inf,
                             dist.log_beyond(high, above=True) if hi >= high else -math.inf)  # fmt: skip
        return _crossing(f"tolerances.{key}", f"`{key}` ({dist.dist}) outside {allowed}", float(log_p))
    return None


def inertia_notes(campaign: CampaignSpec, vehicle: VehicleConfig) -> list[str]:
    """I_x < I (and the yaw inertia) for every sampled vehicle (the MassProperties rule), but
    for a share of at most e^LOG_CROSSING (then the notes of `_crossing`). The share is bounded
    by P(I_x > c) + P(I < c) at the best c between the two (on a grid), whatever their
    correlation."""
    fields = numeric_fields(vehicle)
    roll_path = "mass.roll_inertia_slug_ft2"

    def dist_of(path: str) -> Any:
        return campaign.tolerances.get(path) or Fixed(dist="fixed", value=fields[path])

    roll, notes = dist_of(roll_path), []
    for path in ("mass.pitch_inertia_slug_ft2", "mass.yaw_inertia_slug_ft2"):
        lateral = dist_of(path) if path in fields else None
        if lateral is None or roll.support()[2] < lateral.support()[0]:
            continue
        grid = np.linspace(fields[roll_path], fields[path], 2001)
        log_p = np.logaddexp(roll.log_beyond(grid, above=True), lateral.log_beyond(grid, above=False)).min()
        notes.append(_crossing("tolerances", f"I_x reaching `{path}` (Eq. 18 needs I > I_x)", float(log_p), bound=True))
    return [note for note in notes if note]

