"""Point-mass (3-DOF) ballistic re-entry, the trajectory of the analytical roll program.

Drag is the axial force C_A q S (small incidence); no lift. Flat earth with constant g, or a
non-rotating spherical earth with inverse-square gravity. All trajectories of a batch are
integrated together by fixed-step RK4 on one time grid; each stops at the end altitude.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tolerance.physics.aero import AeroTables
from tolerance.physics.atmosphere import Atmosphere


@dataclass(frozen=True)
class Earth:
    """gravity_ft_s2 at the surface; radius_ft None for the flat earth (constant g)."""

    gravity_ft_s2: float
    radius_ft: float | None = None

    def gravity(self, h_ft: np.ndarray) -> np.ndarray:
        if self.radius_ft is None:
            return np.full_like(h_ft, self.gravity_ft_s2)
        return self.gravity_ft_s2 * (self.radius_ft / (self.radius_ft + h_ft)) ** 2

    def centripetal(self, h_ft: np.ndarray) -> np.ndarray:
        """1 / r, the curvature term of the flight-path equation (0 on the flat earth)."""
        if self.radius_ft is None:
            return np.zeros_like(h_ft)
        return 1.0 / (self.radius_ft + h_ft)


@dataclass(frozen=True)
class FlightConditions:
    """Trajectories of n_traj groups sampled every `step_s` from t = 0.

    Arrays are (n_traj, n_samples); `last` (n_traj,) is each one's last valid sample index.
    Coefficients are the tables evaluated along each trajectory's Mach history."""

    step_s: float
    h_ft: np.ndarray
    v_ft_s: np.ndarray
    gamma_rad: np.ndarray
    rho_slug_ft3: np.ndarray
    q_psf: np.ndarray
    mach: np.ndarray
    ca: np.ndarray
    cna: np.ndarray
    cma: np.ndarray
    cmq: np.ndarray
    clp: np.ndarray
    last: np.ndarray

    @property
    def t_s(self) -> np.ndarray:
        return np.arange(self.h_ft.shape[1]) * self.step_s

    def max_q_index(self) -> np.ndarray:
        """Index of maximum dynamic pressure within each valid span, shape (n_traj,)."""
        valid = np.arange(self.q_psf.shape[1]) <= self.last[:, None]
        return np.argmax(np.where(valid, self.q_psf, -np.inf), axis=1)


def _derivatives(h, v, gamma, mass, area, aero, atmosphere, earth):
    rho = atmosphere.density(h)
    q = 0.5 * rho * v * v
    # Constant coefficients need no Mach number (the speed of sound is the costly part here).
    ca = aero.at("ca", v / atmosphere.speed_of_sound(h)) if aero.mach.size > 1 else aero.ca[:, 0]
    g = earth.gravity(h)
    sin_g, cos_g = np.sin(gamma), np.cos(gamma)
    v_dot = -q * area * ca / mass - g * sin_g
    gamma_dot = (v * earth.centripetal(h) - g / v) * cos_g
    h_dot = v * sin_g
    return h_dot, v_dot, gamma_dot


def point_mass_trajectory(
    altitude_ft: np.ndarray,
    velocity_ft_s: np.ndarray,
    flight_path_angle_rad: np.ndarray,
    mass_slug: np.ndarray,
    area_ft2: np.ndarray,
    aero: AeroTables,
    atmosphere: Atmosphere,
    earth: Earth,
    step_s: float,
    max_time_s: float,
    end_altitude_ft: float,
) -> FlightConditions:
    """Integrate n_traj point-mass entries (all inputs shape (n_traj,)) by RK4 with `step_s`."""
    h = np.array(altitude_ft, dtype=float)
    v = np.array(velocity_ft_s, dtype=float)
    gamma = np.array(flight_path_angle_rad, dtype=float)
    n_max = int(np.floor(max_time_s / step_s + 1e-9))
    rows = [(h.copy(), v.copy(), gamma.copy())]
    alive = h > end_altitude_ft
    last = np.zeros(h.shape, dtype=np.int64)
    args = (mass_slug, area_ft2, aero, atmosphere, earth)
    for k in range(1, n_max + 1):
        if not alive.any():
            break
        k1 = _derivatives(h, v, gamma, *args)
        k2 = _derivatives(*(x + 0.5 * step_s * dx for x, dx in zip((h, v, gamma), k1)), *args)
        k3 = _derivatives(*(x + 0.5 * step_s * dx for x, dx in zip((h, v, gamma), k2)), *args)
        k4 = _derivatives(*(x + step_s * dx for x, dx in zip((h, v, gamma), k3)), *args)
        new = [
            x + step_s / 6.0 * (a + 2.0 * b + 2.0 * c + e)
            for x, a, b, c, e in zip((h, v, gamma), k1, k2, k3, k4)
        ]
        alive = alive & (new[0] > end_altitude_ft)
        # A finished trajectory is frozen at its last valid state.
        h, v, gamma = (np.where(alive, n, o) for n, o in zip(new, (h, v, gamma)))
        last = np.where(alive, k, last)
        rows.append((h, v, gamma))
    # Histories time-major (n_samples, n_traj) so per-trajectory parameters broadcast.
    h_hist, v_hist, g_hist = (np.stack([r[i] for r in rows], axis=0) for i in range(3))
    rho = atmosphere.density(h_hist)
    mach = (v_hist / atmosphere.speed_of_sound(h_hist)).T
    return FlightConditions(
        step_s=step_s,
        h_ft=h_hist.T.copy(),
        v_ft_s=v_hist.T.copy(),
        gamma_rad=g_hist.T.copy(),
        rho_slug_ft3=rho.T.copy(),
        q_psf=(0.5 * rho * v_hist * v_hist).T.copy(),
        mach=mach.copy(),
        **{name: aero.at(name, mach) for name in ("ca", "cna", "cma", "cmq", "clp")},
        last=last,
    )
