"""Point-mass (3-DOF) ballistic re-entry, the trajectory of the analytical roll program.

Drag is the axial force C_A q S (small incidence); no lift. Flat earth with constant g, or a
non-rotating spherical earth with inverse-square gravity. All trajectories of a batch are
integrated together by fixed-step RK4 on one time grid (a compiled kernel, one trajectory per
thread); each stops at the end altitude.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numba import njit, prange

from tolerance.physics.aero import AeroTables, lookup_row
from tolerance.physics.atmosphere import Atmosphere, on_grid, tabulate_distinct


@dataclass(frozen=True)
class Earth:
    """gravity_ft_s2 at the surface; radius_ft None for the flat earth (constant g), else
    inverse-square gravity g0 (R / (R + h))^2 of a non-rotating sphere."""

    gravity_ft_s2: float
    radius_ft: float | None = None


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

    def regroup(self, index: np.ndarray, aero: AeroTables) -> FlightConditions:
        """Rows `index` of these trajectories, with the coefficient histories of `aero` (one
        table per new row) along them."""
        taken = {name: getattr(self, name)[index] for name in ("h_ft", "v_ft_s", "gamma_rad", "rho_slug_ft3", "q_psf", "mach", "last")}
        return replace(self, **taken, **{name: aero.at(name, taken["mach"]) for name in COEFFICIENTS})

    def max_q_index(self) -> np.ndarray:
        """Index of maximum dynamic pressure within each valid span, shape (n_traj,)."""
        valid = np.arange(self.q_psf.shape[1]) <= self.last[:, None]
        return np.argmax(np.where(valid, self.q_psf, -np.inf), axis=1)


COEFFICIENTS = ("ca", "cna", "cma", "cmq", "clp")
TABLE_MARGIN_FT = 20000.0  # the atmosphere is tabulated this far below the ground and above the entry


@njit(cache=True, error_model="numpy")
def _rates(h, v, gamma, mass, area, nodes, ca, log_rho, sound, h0, dh, radius, g0):
    """(dh/dt, dV/dt, dgamma/dt) of a ballistic point mass; radius 0: the flat earth."""
    q = 0.5 * np.exp(on_grid(log_rho, h0, dh, h)) * v * v
    drag = q * area * lookup_row(nodes, ca, v / on_grid(sound, h0, dh, h)) / mass
    g = g0 if radius == 0.0 else g0 * (radius / (radius + h)) ** 2
    curvature = 0.0 if radius == 0.0 else 1.0 / (radius + h)  # 1 / r of the flight-path equation
    sin_g, cos_g = np.sin(gamma), np.cos(gamma)
    return v * sin_g, -drag - g * sin_g, (v * curvature - g / v) * cos_g


@njit(parallel=True, cache=True, error_model="numpy")
def _kernel(h0, v0, gamma0, mass, area, nodes, ca, atm, log_rho, sound, t_h0, t_dh, radius, g0, step, end, out, last):
    """RK4 of each trajectory into out[j, k] = (h, V, gamma, rho, sound speed); a finished
    trajectory is frozen at its last valid state, whose index goes into last[j]."""
    for j in prange(h0.size):
        lr, ss, cj = log_rho[atm[j]], sound[atm[j]], ca[j]
        args = (mass[j], area[j], nodes, cj, lr, ss, t_h0, t_dh, radius, g0)
        h, v, g = h0[j], v0[j], gamma0[j]
        alive = h > end
        for k in range(out.shape[1]):
            if not alive and k > 1:  # frozen: repeat the last sample
                out[j, k] = out[j, k - 1]
                continue
            if k > 0 and alive:
                a1, b1, c1 = _rates(h, v, g, *args)
                a2, b2, c2 = _rates(h + 0.5 * step * a1, v + 0.5 * step * b1, g + 0.5 * step * c1, *args)
                a3, b3, c3 = _rates(h + 0.5 * step * a2, v + 0.5 * step * b2, g + 0.5 * step * c2, *args)
                a4, b4, c4 = _rates(h + step * a3, v + step * b3, g + step * c3, *args)
                new_h = h + step / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
                alive = new_h > end
                if alive:
                    v += step / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                    g += step / 6.0 * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
                    h = new_h
                    last[j] = k
            out[j, k, 0], out[j, k, 1], out[j, k, 2] = h, v, g
            out[j, k, 3] = np.exp(on_grid(lr, t_h0, t_dh, h))
            out[j, k, 4] = on_grid(ss, t_h0, t_dh, h)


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
    """Integrate n_traj point-mass entries (all inputs shape (n_traj,); the atmosphere's
    parameters scalars or (n_traj,)) by RK4 with `step_s`, compiled, one trajectory per thread.
    Density and speed of sound come from tables of each distinct atmosphere every 10 ft."""
    h0 = np.ascontiguousarray(altitude_ft, dtype=float)
    n = h0.size
    table, index = tabulate_distinct(atmosphere, n, -TABLE_MARGIN_FT,
                                     float(h0.max()) + TABLE_MARGIN_FT)  # fmt: skip
    out = np.empty((n, int(np.floor(max_time_s / step_s + 1e-9)) + 1, 5))
    last = np.zeros(n, dtype=np.int64)
    per_traj = [np.ascontiguousarray(np.broadcast_to(x, (n,)), dtype=float)
                for x in (velocity_ft_s, flight_path_angle_rad, mass_slug, area_ft2)]  # fmt: skip
    _kernel(h0, *per_traj, aero.mach, np.ascontiguousarray(aero.ca), index, table.log_density, table.sound_speed,
            table.h0_ft, table.step_ft, earth.radius_ft or 0.0, earth.gravity_ft_s2, step_s, end_altitude_ft, out, last)  # fmt: skip
    out = out[:, : int(last.max()) + 1]
    h, v, rho = out[..., 0], out[..., 1], out[..., 3]
    mach = v / out[..., 4]
    return FlightConditions(
        step_s=step_s,
        h_ft=h,
        v_ft_s=v,
        gamma_rad=out[..., 2],
        rho_slug_ft3=rho,
        q_psf=0.5 * rho * v * v,
        mach=mach,
        **{name: aero.at(name, mach) for name in COEFFICIENTS},
        last=last,
    )
