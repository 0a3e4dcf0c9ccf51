"""What each built-in model flies, as data on dotted field paths (tolerance.models.registry's
RollModel.represents and settles), so that checking a campaign against a model imports no
model, and a model's module reads its own declaration from here (tolerance.models.represented
applies them)."""

from __future__ import annotations

from types import SimpleNamespace

from tolerance.specs.vehicle import TENSOR_FIELDS, AeroRow, AeroScale

VEHICLE_GROUPS = ("mass.", "aero.", "entry.", "atmosphere.", "earth.", "asymmetry.")
# What every model flies: the point-mass trajectory (entry, mass and reference geometry,
# atmosphere, earth), the aerodynamic table and its scales, the roll of an axisymmetric body
# with a c.g. offset and trim moments (pitch = yaw inertia, principal axes on the body's).
TRAJECTORY = ("mass.mass_slug", "mass.reference_area_ft2", "mass.reference_length_ft", "entry.velocity_ft_s",
              "entry.flight_path_angle_deg", "entry.altitude_ft", "atmosphere.sea_level_density_slug_ft3",
              "atmosphere.scale_height_ft", "earth.gravity_ft_s2", "earth.radius_ft")  # fmt: skip
AERO = (*(f"aero.table.*.{field}" for field in AeroRow.model_fields), *(f"aero.scale.{name}" for name in AeroScale.model_fields))
AXISYMMETRIC_ROLL = ("mass.pitch_inertia_slug_ft2", "mass.roll_inertia_slug_ft2", "entry.roll_rate_rad_s",
                     "asymmetry.cg_offset_y_ft", "asymmetry.cg_offset_z_ft", "asymmetry.cm0", "asymmetry.cn0")  # fmt: skip
# The entry incidence and transverse rates: the start of the angular motion.
ENTRY_TRANSIENT = ("entry.alpha_deg", "entry.beta_deg", "entry.pitch_rate_rad_s", "entry.yaw_rate_rad_s")
# A tilted principal axis and unequal transverse inertias (docs/physics.md, Eqs. I1-I7): the
# body-fixed inertial moment and the real two-axis trim of the analytical and linear models.
TILT_AND_INERTIAS = tuple(f for f in TENSOR_FIELDS if f not in AXISYMMETRIC_ROLL)
# A rigid-body simulation: every field of every vehicle group.
EVERY_FIELD = tuple(f"{group}*" for group in VEHICLE_GROUPS)
# The built-in models' declarations (tolerance.models.registry.REGISTRY's names).
DECLARED = {
    "analytical": SimpleNamespace(represents=(*TRAJECTORY, *AERO, *AXISYMMETRIC_ROLL, *TILT_AND_INERTIAS),
                                  # the rolling trim follows p quasi-statically: the entry's angular motion has died out
                                  settles=ENTRY_TRANSIENT),
    "linear": SimpleNamespace(represents=(*TRAJECTORY, *AERO, *AXISYMMETRIC_ROLL, *TILT_AND_INERTIAS, *ENTRY_TRANSIENT),
                              settles=()),
    "sixdof": SimpleNamespace(represents=EVERY_FIELD, settles=()),
    "jsbsim": SimpleNamespace(represents=EVERY_FIELD, settles=()),
}  # fmt: skip
