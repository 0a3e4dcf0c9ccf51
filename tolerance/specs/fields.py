"""Which fields of a vehicle a batch takes per vehicle, and which its trajectory depends on:
rules on dotted paths alone (no arrays, no physics), read by the models' batches
(tolerance.models.batch), the check of a campaign against its vehicle and the memory estimate
(tolerance.specs.limits), so that those import no numerics."""

from __future__ import annotations

from collections.abc import Iterable

from tolerance.specs.errors import SpecError
from tolerance.specs.vehicle import VehicleConfig, numeric_fields

# Fields the flight conditions of a vehicle depend on (prefixes): vehicles that share all of
# them share one row of FlightConditions (its trajectory and coefficient histories).
TRAJECTORY_FIELDS = ("mass.mass_slug", "mass.reference_area_ft2", "entry.velocity_ft_s",
                     "entry.flight_path_angle_deg", "entry.altitude_ft", "aero.", "atmosphere.", "earth.")  # fmt: skip


def moves_trajectory(path: str) -> bool:
    """Whether a per-vehicle value of field `path` gives the vehicle flight conditions of its own."""
    return path.startswith(TRAJECTORY_FIELDS)


def shares_trajectory(perturbed: Iterable[str]) -> bool:
    """Whether every vehicle of a campaign that perturbs the fields `perturbed` flies one
    trajectory (the base config's): the one rule the runner (tolerance.models.batch.shared_flight)
    and the memory estimate (tolerance.specs.limits) read."""
    return not any(moves_trajectory(path) for path in perturbed)

# Stored flight conditions the analytical model holds at once (about 20 MB at the default step):
# a batch of more trajectory groups flies in pieces of this many (tolerance.models.analytical).
MAX_TRAJECTORIES = 512

# Groups whose numeric fields the models read per vehicle; the others (numerics, classifier,
# earth) and the Mach nodes of the aero table are read from the base config, for the whole batch.
PER_VEHICLE_GROUPS = ("mass.", "entry.", "asymmetry.", "atmosphere.", "aero.table.", "aero.scale.")


def per_vehicle_fields(config: VehicleConfig) -> tuple[str, ...]:
    """The numeric fields of `config` that take a per-vehicle value (dotted paths)."""
    return tuple(p for p in numeric_fields(config) if p.startswith(PER_VEHICLE_GROUPS) and not _is_mach_node(p))


def _is_mach_node(path: str) -> bool:
    return path.startswith("aero.table.") and path.endswith(".mach")


def check_per_vehicle(config: VehicleConfig, path: str) -> None:
    """SpecError unless `path` is one of per_vehicle_fields(config)."""
    if path not in numeric_fields(config):
        raise SpecError(f"`{path}` is not a numeric field of the vehicle config")
    if _is_mach_node(path):
        raise SpecError(f"`{path}`: Mach nodes are shared by the batch and take no per-vehicle value")
    if path not in per_vehicle_fields(config):
        groups = ", ".join(f"{g.rstrip('.')}.*" for g in PER_VEHICLE_GROUPS)
        raise SpecError(
            f"`{path}` takes no per-vehicle value: the models read it from the vehicle config for the whole batch "
            f"(per-vehicle fields: {groups}); give it one value with the campaign's `set`"
        )
