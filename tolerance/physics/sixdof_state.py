"""The 6-DOF's layout and inputs: the rows of a vehicle's state, of its parameters, of the flight
conditions a derivative evaluation gives and of the history columns; the rigid vehicles and
their entry states (tolerance.physics.sixdof integrates them).

Body axes X forward along the centreline, Y right, Z down; the c.g. at (0, dY, dZ) from the
centreline reference point where the aerodynamic coefficients act. The state of a vehicle,
shape (N_STATE,), rows S_*:
  x, y, z [ft], vx, vy, vz [ft/s] : c.g. position and velocity in a local inertial frame with
      its origin on the surface below the entry point, x downrange, z down (the non-rotating
      spherical earth's centre at (0, 0, R)); air at rest in that frame;
  e0, e1, e2, e3 : unit attitude quaternion, scalar first, body to inertial;
  p, q, r [rad/s] : body rates.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

# Rows of the state (the kernels' state arrays are (N_STATE, n): a row per quantity).
S_X, S_Y, S_Z, S_VX, S_VY, S_VZ, S_E0, S_E1, S_E2, S_E3, S_P, S_Q, S_R = range(13)
N_STATE = 13
POSITION, VELOCITY = slice(S_X, S_Z + 1), slice(S_VX, S_VZ + 1)
QUATERNION, RATES = slice(S_E0, S_E3 + 1), slice(S_P, S_R + 1)
# Per-vehicle parameter rows of the kernel's `par` array (1/m and 1/W: multiplied, not divided):
# the inertia tensor J (row-major, 9 rows from J0) and its inverse (from JINV0).
INV_MASS, AREA, LENGTH, DY, DZ, CM0, CN0, INV_WEIGHT, P0, J0, JINV0 = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 18
J_XX, J_YY, J_ZZ = J0, J0 + 4, J0 + 8  # the tensor's diagonal
N_PAR = 27
# Flight conditions of one derivative evaluation (at the state it was given): altitude ft,
# airspeed ft/s, Mach, dynamic pressure psf, C_m_alpha, lateral load factor g, and the
# velocity of the reference point in body axes (u, v, w) ft/s.
A_H, A_V, A_MACH, A_Q, A_CMA, A_GN, A_U, A_VB, A_W = range(9)
N_AUX = 9
# History columns: time, the state, the conditions, p_cr.
H_T = 0
H_STATE = 1
H_AUX = H_STATE + N_STATE
H_PCR = H_AUX + N_AUX
N_HIST = H_PCR + 1
H_POSITION = slice(H_STATE + S_X, H_STATE + S_Z + 1)
H_VELOCITY = slice(H_STATE + S_VX, H_STATE + S_VZ + 1)
H_QUATERNION = slice(H_STATE + S_E0, H_STATE + S_E3 + 1)
H_RATES = slice(H_STATE + S_P, H_STATE + S_R + 1)
H_ROLL_RATE = H_STATE + S_P
H_CONDITIONS = slice(H_AUX, H_AUX + N_AUX)


@dataclass(frozen=True)
class RigidVehicles:
    """n rigid vehicles, all (n,) except inertia (n, 3, 3) slug ft^2 about the c.g.

    mass_slug, area_ft2 (S), length_ft (d), cg_offset_y_ft, cg_offset_z_ft (c.g. from the
    reference point), cm0, cn0 (body axes), weight_lb (for g_N), p0_rad_s (entry roll rate,
    for the sign-change rule), atmosphere (row of the AtmosphereTable each flies in).
    p_cr (Eq. 18) uses the mean transverse inertia (J[1, 1] + J[2, 2]) / 2 and the roll inertia
    J[0, 0], as the analytical program does (docs/physics.md, "p_cr with unequal inertias")."""

    mass_slug: np.ndarray
    inertia: np.ndarray
    area_ft2: np.ndarray
    length_ft: np.ndarray
    cg_offset_y_ft: np.ndarray
    cg_offset_z_ft: np.ndarray
    cm0: np.ndarray
    cn0: np.ndarray
    weight_lb: np.ndarray
    p0_rad_s: np.ndarray
    atmosphere: np.ndarray

    def take(self, index: np.ndarray) -> RigidVehicles:
        return RigidVehicles(*(np.asarray(getattr(self, f.name))[index] for f in fields(self)))

    def packed(self) -> np.ndarray:
        """The kernel's (N_PAR, n) parameter array, a row per parameter."""
        scalars = [1.0 / np.asarray(self.mass_slug), self.area_ft2, self.length_ft, self.cg_offset_y_ft, self.cg_offset_z_ft,
                   self.cm0, self.cn0, 1.0 / np.asarray(self.weight_lb), self.p0_rad_s]  # fmt: skip
        n = np.asarray(self.mass_slug).size
        j = np.broadcast_to(self.inertia, (n, 3, 3))
        cols = [np.broadcast_to(np.asarray(a, dtype=float), (n,))[:, None] for a in scalars]
        return np.ascontiguousarray(np.concatenate(cols + [j.reshape(n, 9), np.linalg.inv(j).reshape(n, 9)], axis=1).T)


def _wind_to_body(alpha, beta) -> np.ndarray:
    """Components in the frame with incidences (alpha, beta) of a vector given in wind axes:
    maps (1, 0, 0) to (cos a cos b, sin b, sin a cos b). Shape (n, 3, 3)."""
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    return np.stack([np.stack([ca * cb, -ca * sb, -sa], -1), np.stack([sb, cb, 0 * sa], -1),
                     np.stack([sa * cb, -sa * sb, ca], -1)], -2)  # fmt: skip


def _about_x(angle) -> np.ndarray:
    """Components in a frame turned by `angle` about X: v' = (v_x, c v_y + s v_z, -s v_y + c v_z)."""
    c, s, one, zero = np.cos(angle), np.sin(angle), np.ones_like(angle), np.zeros_like(angle)
    return np.stack([np.stack([one, zero, zero], -1), np.stack([zero, c, s], -1), np.stack([zero, -s, c], -1)], -2)


def _quaternion(r: np.ndarray) -> np.ndarray:
    """Unit quaternions (n, 4), scalar first, of rotation matrices (n, 3, 3) (Shepperd's method)."""
    out = np.empty((r.shape[0], 4))
    for k, m in enumerate(r):
        tr = np.trace(m)
        i = int(np.argmax([tr, m[0, 0], m[1, 1], m[2, 2]]))
        if i == 0:
            w = np.sqrt(1.0 + tr) * 2.0
            q = [0.25 * w, (m[2, 1] - m[1, 2]) / w, (m[0, 2] - m[2, 0]) / w, (m[1, 0] - m[0, 1]) / w]
        elif i == 1:
            w = np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2.0
            q = [(m[2, 1] - m[1, 2]) / w, 0.25 * w, (m[0, 1] + m[1, 0]) / w, (m[0, 2] + m[2, 0]) / w]
        elif i == 2:
            w = np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2.0
            q = [(m[0, 2] - m[2, 0]) / w, (m[0, 1] + m[1, 0]) / w, 0.25 * w, (m[1, 2] + m[2, 1]) / w]
        else:
            w = np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2.0
            q = [(m[1, 0] - m[0, 1]) / w, (m[0, 2] + m[2, 0]) / w, (m[1, 2] + m[2, 1]) / w, 0.25 * w]
        out[k] = q
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def initial_state(altitude_ft, velocity_ft_s, gamma_rad, alpha_rad, beta_rad, p, q, r, offset_angle_rad=0.0) -> np.ndarray:
    """Entry states (n, N_STATE): c.g. velocity of speed V along the flight-path angle gamma, the body
    turned so that this velocity has incidences alpha = atan(w/u), beta = asin(v/V) in body
    axes, body rates (p, q, r) rad/s. Inputs (n,) or scalars.

    The bank about the velocity is fixed in the frame of the c.g. offset (turned by
    offset_angle = atan2(dZ, dY) about X): its wind axes have Y horizontal. Relabelling the
    body axes by a rotation about X then leaves the physical entry unchanged."""
    h, v, g, a, b, p, q, r, th = np.broadcast_arrays(
        *(np.atleast_1d(np.asarray(x, dtype=float)) for x in (altitude_ft, velocity_ft_s, gamma_rad, alpha_rad, beta_rad, p, q, r, offset_angle_rad))
    )  # fmt: skip
    n = h.size
    cg, sg, zero = np.cos(g), np.sin(g), np.zeros_like(g)
    # Inertial to wind axes: x_w along the velocity, y_w horizontal (right), z_w = x_w x y_w.
    wind = np.stack([np.stack([cg, zero, -sg], -1), np.stack([zero, zero + 1.0, zero], -1), np.stack([sg, zero, cg], -1)], -2)
    # Incidences in the offset frame: the body velocity direction turned about X.
    direction = np.einsum("nij,nj->ni", _wind_to_body(a, b), np.tile([1.0, 0.0, 0.0], (n, 1)))
    d_off = np.einsum("nij,nj->ni", _about_x(th), direction)
    a_off, b_off = np.arctan2(d_off[:, 2], d_off[:, 0]), np.arcsin(np.clip(d_off[:, 1], -1.0, 1.0))
    # inertial -> wind -> offset frame -> body
    to_body = np.einsum("nji,njk,nkl->nil", _about_x(th), _wind_to_body(a_off, b_off), wind)
    state = np.zeros((n, N_STATE))
    state[:, S_Z] = -h
    state[:, S_VX], state[:, S_VZ] = v * cg, -v * sg
    state[:, QUATERNION] = _quaternion(np.transpose(to_body, (0, 2, 1)))
    state[:, S_P], state[:, S_Q], state[:, S_R] = p, q, r
    return state
