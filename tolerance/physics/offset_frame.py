"""The vehicles of the analytical program and the linear model in the frame of their c.g.
offset (offset along +Y), as the kernels take them, and the turn about X into that frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The rows of RollVehicles.per_vehicle (the first rows of the roll kernels' blocks):
MASS, AREA, LENGTH, INERTIA, ROLL_INERTIA, WEIGHT, OFFSET, CM0, CN0, P0 = range(10)
# then the factors of a tilt and unequal inertias (Eqs. I6-I7): I_xy, I_xz, I_yz, (I_y - I_z) / 2
# over I - I_x, and I_xy, I_xz, I_y - I_z, I_yz over I_x; TILTED 1.0 where any is not 0.
TILT_Y, TILT_Z, Q_RE, Q_IM, ROLL_XY, ROLL_XZ, ROLL_DJ, ROLL_YZ, TILTED = range(10, 19)
N_VEHICLE = 19


@dataclass(frozen=True)
class RollVehicles:
    """n vehicles in the frame of their c.g. offset (offset along +Y).

    traj : (n,) int, row of the FlightConditions each flies; the rest (n,) float:
    mass_slug, area_ft2, length_ft (d), inertia_slug_ft2 (I, the mean transverse inertia
    (I_y + I_z) / 2), roll_inertia_slug_ft2 (I_x), weight_lb, offset_ft (|c.g. offset| >= 0),
    cm0, cn0 (offset frame), p0_rad_s; and in the offset frame (tolerance.physics.inertia.
    offset_frame_inertia), 0 for the paper's vehicle: half_difference_slug_ft2 ((I_y - I_z) / 2),
    product_yz_slug_ft2, product_xy_slug_ft2, product_xz_slug_ft2 (I_yz = sum(m y z) etc.)."""

    traj: np.ndarray
    mass_slug: np.ndarray
    area_ft2: np.ndarray
    length_ft: np.ndarray
    inertia_slug_ft2: np.ndarray
    roll_inertia_slug_ft2: np.ndarray
    weight_lb: np.ndarray
    offset_ft: np.ndarray
    cm0: np.ndarray
    cn0: np.ndarray
    p0_rad_s: np.ndarray
    half_difference_slug_ft2: np.ndarray | float = 0.0
    product_yz_slug_ft2: np.ndarray | float = 0.0
    product_xy_slug_ft2: np.ndarray | float = 0.0
    product_xz_slug_ft2: np.ndarray | float = 0.0

    def per_vehicle(self) -> np.ndarray:
        """(N_VEHICLE, n): the rows MASS .. TILTED of the kernels."""
        fields = ("mass_slug", "area_ft2", "length_ft", "inertia_slug_ft2", "roll_inertia_slug_ft2", "weight_lb",
                  "offset_ft", "cm0", "cn0", "p0_rad_s")  # fmt: skip
        n = self.traj.size
        rows = [np.broadcast_to(np.asarray(getattr(self, f), dtype=float), (n,)) for f in fields]
        lateral, roll = rows[INERTIA] - rows[ROLL_INERTIA], rows[ROLL_INERTIA]
        pxy, pxz, pyz, half = (np.broadcast_to(np.asarray(a, dtype=float), (n,)) for a in (
            self.product_xy_slug_ft2, self.product_xz_slug_ft2, self.product_yz_slug_ft2, self.half_difference_slug_ft2))  # fmt: skip
        tilted = (pxy != 0.0) | (pxz != 0.0) | (pyz != 0.0) | (half != 0.0)
        rows += [pxy / lateral, pxz / lateral, pyz / lateral, half / lateral, pxy / roll, pxz / roll, 2.0 * half / roll,
                 pyz / roll, tilted.astype(float)]  # fmt: skip
        return np.stack(rows)


def turn_about_x(y, z, angle):
    """The (y, z) components of a vector in axes turned by `angle` about X (from +Y toward +Z)."""
    c, s = np.cos(angle), np.sin(angle)
    return c * y + s * z, -s * y + c * z


def rotate_to_offset_frame(dy, dz, cm0, cn0):
    """Rotate about X so the c.g. offset lies along +Y (the paper: 'a simple rotation of the
    axes'). The trim-moment vector (C_m0 about Y, C_n0 about Z) turns with it.
    Returns (|offset|, C_m0', C_n0'), arrays of the broadcast shape."""
    dy, dz, cm0, cn0 = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (dy, dz, cm0, cn0)))
    return (np.hypot(dy, dz), *turn_about_x(cm0, cn0, np.arctan2(dz, dy)))
