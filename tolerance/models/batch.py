"""A batch of vehicles: one base config and per-vehicle columns for any of its numeric fields.

This is the edge where specs become arrays. Columns are keyed by the field's dotted path
(`asymmetry.cn0`, `mass.mass_slug`, `aero.table.0.ca`); trajectories are computed once per
distinct set of the fields they depend on.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from tolerance.physics.aero import AeroTables
from tolerance.physics.inertia import MAX_SMALL_TILT_RAD, offset_frame_inertia, tilt_angle, tilt_products
from tolerance.physics.atmosphere import ExponentialAtmosphere, StandardAtmosphere
from tolerance.physics.offset_frame import RollVehicles, rotate_to_offset_frame
from tolerance.specs.fields import check_per_vehicle, moves_trajectory, shares_trajectory
from tolerance.physics.trajectory import Earth, FlightConditions, PointMasses, integrate, point_masses
from tolerance.specs.loading import SpecError
from tolerance.specs.vehicle import TENSOR_FIELDS, VehicleConfig, field_limits, numeric_fields, tensor_fault_of
from tolerance.units import RAD_PER_DEG

# AeroTables attribute -> the table's field; aero.scale.<attribute> multiplies the column
AERO_COEFFICIENTS = {"ca": "ca", "cna": "cna_per_rad", "cma": "cma_per_rad", "cmq": "cmq_per_rad", "clp": "clp_per_rad",
                     "cl0": "cl0"}  # fmt: skip


# Fewer vehicles than this to a trajectory, on average: a model integrates each vehicle's
# point-mass trajectory alongside its roll (nothing stored), rather than once per group and stored.
FUSED_BELOW = 16


def _drives_point_mass(path: str) -> bool:
    """A field the point-mass integration itself uses: all but the aero slopes, which only
    enter the coefficient histories along the trajectory."""
    return moves_trajectory(path) and (not path.startswith("aero.") or path.endswith(".ca"))


class Groups(NamedTuple):
    """Vehicles grouped by the values of some fields: `first`, the index of each group's first
    vehicle (groups,); `of_vehicle`, the group of each vehicle (n,)."""

    first: np.ndarray
    of_vehicle: np.ndarray


@dataclass(frozen=True)
class Batch:
    """n vehicles: `config` for the model choices, `columns` (n,) for every numeric field."""

    config: VehicleConfig
    columns: Mapping[str, np.ndarray]

    @property
    def n(self) -> int:
        return next(iter(self.columns.values())).size

    def __getitem__(self, path: str) -> np.ndarray:
        return self.columns[path]

    def _groups(self, selects) -> Groups:
        """The groups of vehicles over the fields `selects`."""
        keys = [p for p, v in self.columns.items() if selects(p) and np.ptp(v) > 0]
        if not keys:
            return Groups(np.zeros(1, dtype=np.int64), np.zeros(self.n, dtype=np.int64))
        table = np.stack([self.columns[k] for k in keys], axis=1)
        _, first, inverse = np.unique(table, axis=0, return_index=True, return_inverse=True)
        return Groups(first, inverse.reshape(-1))

    @cached_property
    def trajectory_groups(self) -> Groups:
        """Groups of vehicles with the same flight conditions (the rows of FlightConditions)."""
        return self._groups(moves_trajectory)

    @cached_property
    def point_mass_groups(self) -> Groups:
        """Groups of vehicles that fly the same point-mass trajectory."""
        return self._groups(_drives_point_mass)

    @property
    def on_base_trajectory(self) -> bool:
        """Every vehicle flies the base config's trajectory (no trajectory field differs from it)."""
        base = numeric_fields(self.config)
        return all(np.all(v == base[p]) for p, v in self.columns.items() if moves_trajectory(p))

    def take(self, index: np.ndarray) -> Batch:
        return Batch(self.config, {k: v[index] for k, v in self.columns.items()})


def mostly_distinct(batch: Batch) -> bool:
    """Fewer than FUSED_BELOW vehicles to a trajectory on average (fly the batch fused): one
    field that the flight conditions depend on, with more distinct values than that allows,
    tells (cheaper than grouping the batch)."""

    def too_many(count: int) -> bool:
        return count * FUSED_BELOW > batch.n

    columns = (v for path, v in batch.columns.items() if moves_trajectory(path))
    return any(too_many(np.unique(v).size) for v in columns) or too_many(batch.trajectory_groups.first.size)


def make_batch(
    config: VehicleConfig, overrides: Mapping[str, np.ndarray] | None = None, n: int | None = None,
    ids: np.ndarray | None = None,
) -> Batch:  # fmt: skip
    """The base config repeated n times, with per-vehicle values for the fields in `overrides`
    (each one of per_vehicle_fields(config), within its constraints, and I_x below the pitch and
    yaw inertias); `ids` names the vehicles in errors (a campaign's sample ids)."""
    base = numeric_fields(config)
    overrides = {k: np.asarray(v, dtype=float).reshape(-1) for k, v in (overrides or {}).items()}
    for path, values in overrides.items():
        check_per_vehicle(config, path)
        if not np.all(np.isfinite(values)):
            raise SpecError(f"`{path}`: per-vehicle values must be finite")
    sizes = {v.size for v in overrides.values()} | ({n} if n is not None else set())
    if len(sizes) > 1:
        raise SpecError(f"per-vehicle columns disagree in length: {sorted(sizes)}")
    size = sizes.pop() if sizes else 1
    columns = {k: overrides.get(k, np.full(size, v)) for k, v in base.items()}
    _check_values(config, overrides, columns, ids)
    return Batch(config, columns)


def _check_values(config: VehicleConfig, overrides: Mapping[str, np.ndarray], columns: Mapping[str, np.ndarray], ids) -> None:
    """SpecError naming the first vehicle whose value leaves its field's range, or whose roll
    inertia reaches its pitch or yaw inertia (a tolerance may cross them with a negligible
    probability: tolerance.specs.support.CROSSING_SIGMA)."""

    def refuse(bad: np.ndarray, what: Callable[[int], str]) -> None:
        i = int(np.argmax(bad))
        who = f"sample {int(ids[i])}" if ids is not None else f"vehicle {i} of the batch"
        raise SpecError(f"{who}: {what(i)}; this draw cannot be flown: narrow the tolerance or bound it (truncnormal)")

    for path, values in overrides.items():
        low, low_in, high, high_in = field_limits(config, path)
        bad = (values < low) | (values > high) | ((values == low) & (not low_in)) | ((values == high) & (not high_in))
        if bad.any():
            refuse(bad, lambda i: f"`{path}` = {float(values[i])!r} is outside its range")
    roll = columns["mass.roll_inertia_slug_ft2"]
    for path in ("mass.pitch_inertia_slug_ft2", "mass.yaw_inertia_slug_ft2"):
        if path in columns and (path in overrides or "mass.roll_inertia_slug_ft2" in overrides):
            bad = roll >= columns[path]
            if bad.any():
                lateral = columns[path]
                refuse(bad, lambda i: f"the roll inertia {float(roll[i])!r} reaches `{path}` = {float(lateral[i])!r} (Eq. 18 needs I > I_x)")
    if any(path in overrides for path in TENSOR_FIELDS):
        pitch = columns["mass.pitch_inertia_slug_ft2"]
        tilt = np.hypot(columns["asymmetry.principal_axis_tilt_y_rad"], columns["asymmetry.principal_axis_tilt_z_rad"])
        if (tilt >= 0.25 * np.pi).any():
            refuse(tilt >= 0.25 * np.pi, lambda i: f"its principal-axis tilt {float(tilt[i])!r} rad reaches pi/4 "
                   "(`asymmetry.principal_axis_tilt_y_rad`, `_z_rad`)")  # fmt: skip
        faults = tensor_fault_of(roll, pitch, columns.get("mass.yaw_inertia_slug_ft2", pitch), columns["mass.product_xy_slug_ft2"],
                                 columns["mass.product_xz_slug_ft2"], *(columns[f] for f in TENSOR_FIELDS[-2:]))  # fmt: skip
        if (faults != "").any():
            refuse(faults != "", lambda i: faults[i])


def body_inertia(batch: Batch) -> tuple[np.ndarray, ...]:
    """(I_x, I_y, I_z, I_xy, I_xz) of every vehicle (n,) in body axes, slug ft^2: the yaw inertia
    the pitch one unless given, the products those of the tilt (Eq. I1) added to the given ones."""
    roll, pitch = batch["mass.roll_inertia_slug_ft2"], batch["mass.pitch_inertia_slug_ft2"]
    yaw = batch["mass.yaw_inertia_slug_ft2"] if batch.config.mass.yaw_inertia_slug_ft2 is not None else pitch
    pxy, pxz = tilt_products(batch["asymmetry.principal_axis_tilt_y_rad"], batch["asymmetry.principal_axis_tilt_z_rad"],
                             roll, pitch, yaw)  # fmt: skip
    return roll, pitch, yaw, batch["mass.product_xy_slug_ft2"] + pxy, batch["mass.product_xz_slug_ft2"] + pxz


def check_small_tilt(batch: Batch, inertia: tuple[np.ndarray, ...]) -> None:
    """SpecError when a vehicle's principal axis is tilted beyond MAX_SMALL_TILT_RAD: the linear
    model and the analytical program keep the products to first order (the 6-DOF takes any).
    inertia: the batch's body_inertia."""
    roll, pitch, yaw, pxy, pxz = inertia
    tilted = (pxy != 0.0) | (pxz != 0.0)
    if not tilted.any():
        return
    angle = np.zeros(batch.n)
    angle[tilted] = tilt_angle(roll[tilted], pitch[tilted], yaw[tilted], pxy[tilted], pxz[tilted])
    if angle.max() > MAX_SMALL_TILT_RAD:
        i = int(np.argmax(angle))
        raise SpecError(
            f"vehicle {i} of the batch: its principal axis is tilted by {angle[i]:.4g} rad (`mass.product_xy_slug_ft2`, "
            f"`mass.product_xz_slug_ft2`, `asymmetry.principal_axis_tilt_y_rad`, `_z_rad`), beyond the {MAX_SMALL_TILT_RAD} rad "
            "the linear model and the analytical program take (products of inertia to first order); fly it with the 6-DOF "
            "(--model sixdof), or narrow the tilt"
        )  # fmt: skip


def aero_tables(batch: Batch, rows: np.ndarray) -> AeroTables:
    """The coefficient tables of vehicles `rows`, each column times its aero.scale factor:
    the tables every model flies (trajectories, roll programs, 6-DOF)."""
    table = batch.config.aero.table
    mach = np.array([r.mach for r in table])
    values = {
        name: np.stack([batch[f"aero.table.{i}.{field}"][rows] for i in range(len(table))], axis=1)
        * batch[f"aero.scale.{name}"][rows, None]
        for name, field in AERO_COEFFICIENTS.items()
    }
    return AeroTables(mach, **values)


def atmosphere_of(batch: Batch, rows: np.ndarray):
    if batch.config.atmosphere.model == "us1976":
        return StandardAtmosphere()
    return ExponentialAtmosphere(
        batch["atmosphere.sea_level_density_slug_ft3"][rows], batch["atmosphere.scale_height_ft"][rows]
    )


def earth_of(batch: Batch) -> Earth:
    spec = batch.config.earth
    return Earth(spec.gravity_ft_s2, spec.radius_ft if spec.model == "spherical" else None)


def point_masses_of(batch: Batch, rows: np.ndarray, step_s: float | None = None) -> PointMasses:
    """The point-mass entries of vehicles `rows`, on the grid of `step_s` (default: half the
    roll step, the grid of the analytical program's RK4)."""
    numerics = batch.config.numerics
    return point_masses(
        altitude_ft=batch["entry.altitude_ft"][rows],
        velocity_ft_s=batch["entry.velocity_ft_s"][rows],
        flight_path_angle_rad=batch["entry.flight_path_angle_deg"][rows] * RAD_PER_DEG,
        mass_slug=batch["mass.mass_slug"][rows],
        area_ft2=batch["mass.reference_area_ft2"][rows],
        aero=aero_tables(batch, rows),
        atmosphere=atmosphere_of(batch, rows),
        earth=earth_of(batch),
        step_s=0.5 * numerics.roll_step_s if step_s is None else step_s,
        max_time_s=numerics.max_time_s,
        end_altitude_ft=numerics.end_altitude_ft,
    )


def shared_flight(config: VehicleConfig, perturbed: Iterable[str]) -> FlightConditions | None:
    """The flight conditions that every vehicle of a campaign shares when none of its perturbed
    fields changes a trajectory, else None. A campaign computes them once and hands them to
    its models, for its chunks as for its first calls (then the same kernels)."""
    if not shares_trajectory(perturbed):
        return None
    return flight_conditions(make_batch(config))


def flight_conditions(batch: Batch, step_s: float | None = None) -> FlightConditions:
    """Flight conditions of the batch's trajectory groups, sampled every `step_s` (default:
    half the roll step). Each distinct point-mass trajectory is integrated once; groups that
    differ only in their aero slopes share it."""
    rows, _ = batch.trajectory_groups
    groups = batch.take(rows)
    first, inverse = groups.point_mass_groups
    flight = integrate(point_masses_of(groups, first, step_s))
    # the rows in trajectory-group order: the point-mass groups are sorted by fewer fields
    if np.array_equal(inverse, np.arange(rows.size)):
        return flight
    return flight.regroup(inverse, aero_tables(groups, np.arange(groups.n)))


def roll_vehicles(batch: Batch, own_trajectories: bool = False) -> RollVehicles:
    """The vehicles of the linear model and the analytical program, in the frame of their c.g.
    offset; SpecError for a tilt beyond their small-angle range (check_small_tilt).
    own_trajectories: vehicle i flies trajectory i (a fused kernel's batch), which spares
    grouping the batch by trajectory (an np.unique of its rows, 3 % of a fused chunk)."""
    inertia = body_inertia(batch)
    check_small_tilt(batch, inertia)
    dy, dz = batch["asymmetry.cg_offset_y_ft"], batch["asymmetry.cg_offset_z_ft"]
    offset, cm0, cn0 = rotate_to_offset_frame(dy, dz, batch["asymmetry.cm0"], batch["asymmetry.cn0"])
    _, pitch, yaw, pxy, pxz = inertia
    mean, half_difference, pyz, pxy, pxz = offset_frame_inertia(pitch, yaw, pxy, pxz, np.arctan2(dz, dy))
    return RollVehicles(
        traj=np.arange(batch.n) if own_trajectories else batch.trajectory_groups.of_vehicle,
        mass_slug=batch["mass.mass_slug"],
        area_ft2=batch["mass.reference_area_ft2"],
        length_ft=batch["mass.reference_length_ft"],
        inertia_slug_ft2=mean,
        roll_inertia_slug_ft2=batch["mass.roll_inertia_slug_ft2"],
        weight_lb=batch["mass.mass_slug"] * batch.config.earth.gravity_ft_s2,
        offset_ft=offset,
        cm0=cm0,
        cn0=cn0,
        p0_rad_s=batch["entry.roll_rate_rad_s"],
        half_difference_slug_ft2=half_difference,
        product_yz_slug_ft2=pyz,
        product_xy_slug_ft2=pxy,
        product_xz_slug_ft2=pxz,
    )
