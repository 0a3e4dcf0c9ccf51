"""The vehicles at the ends of every tolerance, flown before a run starts: an input the physics
cannot represent (a C_m_alpha so small that p_cr underflows, trim moments so large that the
trim angle overflows) is refused naming its tolerance, before anything is written.

The ends are the values the sampler can actually draw: the inverse CDF at its extreme
probabilities 2^-53 and 1 - 2^-53 (8.2 standard deviations for a normal). Each tolerance is
varied alone, the others at the vehicle's values; a combination of tolerances that fails only
together is caught by the chunk's own check (tolerance.models.outcome.check_finite).
"""

from __future__ import annotations

import numpy as np

from tolerance.models import get_model
from tolerance.models.batch import make_batch, shared_flight
from tolerance.models.outcome import nonfinite
from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.loading import SpecError
from tolerance.specs.vehicle import VehicleConfig, numeric_fields


def extreme_vehicles(campaign: CampaignSpec) -> list[tuple[str, dict[str, float]]]:
    """(tolerance key, {field: value}) of every extreme vehicle, one tolerance varied at a time."""
    return [(key, values) for key, dist in campaign.tolerances.items() for values in dist.extreme_values(key)]


def top_altitude_ft(campaign: CampaignSpec, vehicle: VehicleConfig) -> float:
    """The highest entry altitude any vehicle of the campaign can have, ft."""
    values = [v["entry.altitude_ft"] for _, v in extreme_vehicles(campaign) if "entry.altitude_ft" in v]
    return float(max(values, default=vehicle.entry.altitude_ft))


def check_extremes(campaign: CampaignSpec, vehicle: VehicleConfig) -> None:
    """SpecError naming the tolerance whose extreme value gives a non-finite input or an outcome
    of the screen model that is not finite."""
    cases = extreme_vehicles(campaign)
    for key, values in cases:
        for field, value in values.items():
            if not np.isfinite(value):
                raise SpecError(f"`tolerances.{key}`: the distribution reaches {value} (`{field}`); narrow it")
    base = numeric_fields(vehicle)
    fields = campaign.perturbed_fields
    columns = {f: np.array([values.get(f, base[f]) for _, values in cases]) for f in fields}
    screen = get_model(campaign.models.screen, campaign.models.external)
    outcome = screen.outcomes(make_batch(vehicle, columns), shared_flight(vehicle, fields))  # as the chunks call it
    bad = nonfinite(outcome).to_numpy()
    if np.any(bad != ""):
        i = int(np.argmax(bad != ""))
        key, values = cases[i]
        shown = ", ".join(f"`{f}` = {v:.6g}" for f, v in values.items())
        raise SpecError(
            f"`tolerances.{key}`: at the end of its range ({shown}) the vehicle's outcome is not finite "
            f"({bad[i]} = {outcome[bad[i]].iloc[i]}): the physics cannot represent such a vehicle; narrow the tolerance"
        )
