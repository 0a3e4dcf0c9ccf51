"""Atmospheres: density, speed of sound and inverse scale height as functions of altitude (ft).

All functions are vectorised over numpy arrays of altitude in ft and return slug/ft^3, ft/s
and 1/ft.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np
from numba import njit

from tolerance.physics import upper_atmosphere as upper
from tolerance.units import FT_PER_M, M_PER_FT, SLUG_FT3_PER_KG_M3

# U.S. Standard Atmosphere 1976, layers to 84.852 km geopotential (86 km geometric); above,
# tolerance.physics.upper_atmosphere.
_R_AIR = upper.R_STAR / upper.M0  # J/(kg K)
_G0 = upper.G0  # m/s^2
_R_EARTH_US76 = upper.R0_KM * 1e3  # m, the standard's radius for geopotential altitude
_GAMMA = 1.4
_BASE_H = np.array([0.0, 11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0, 84852.0])
_LAPSE = np.array([-0.0065, 0.0, 0.001, 0.0028, 0.0, -0.0028, -0.002, 0.0])  # K/m
_UPPER_M = upper.Z_BOTTOM_KM * 1e3  # m, geometric


def _layer_bases() -> tuple[np.ndarray, np.ndarray]:
    temps, pressures = [288.15], [101325.0]
    for i in range(len(_BASE_H) - 1):
        t0, p0, lapse, dh = temps[-1], pressures[-1], _LAPSE[i], _BASE_H[i + 1] - _BASE_H[i]
        t1 = t0 + lapse * dh
        if lapse == 0.0:
            p1 = p0 * np.exp(-_G0 * dh / (_R_AIR * t0))
        else:
            p1 = p0 * (t1 / t0) ** (-_G0 / (_R_AIR * lapse))
        temps.append(t1)
        pressures.append(p1)
    return np.array(temps), np.array(pressures)


_BASE_T, _BASE_P = _layer_bases()


def _geopotential_m(z_m: np.ndarray) -> np.ndarray:
    return _R_EARTH_US76 * z_m / (_R_EARTH_US76 + z_m)


def _lower_layers(z_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Molecular-scale temperature (K) and density (kg/m^3) of the layers below 86 km (the
    geometric altitude z_m clipped to 86 km)."""
    hg = _geopotential_m(np.minimum(z_m, _UPPER_M))
    i = np.clip(np.searchsorted(_BASE_H, hg, side="right") - 1, 0, len(_BASE_H) - 1)
    t = _BASE_T[i] + _LAPSE[i] * (hg - _BASE_H[i])
    lapse = _LAPSE[i]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(
            lapse == 0.0,
            np.exp(-_G0 * (hg - _BASE_H[i]) / (_R_AIR * _BASE_T[i])),
            (t / _BASE_T[i]) ** (-_G0 / (_R_AIR * np.where(lapse == 0.0, 1.0, lapse))),
        )
    return t, _BASE_P[i] * ratio / (_R_AIR * t)


def _upper_lookup(z_m: np.ndarray, values: np.ndarray) -> np.ndarray:
    """A column of the upper table at z_m, linear on its 10-m grid; past 1,000 km the last
    interval's line continues."""
    table = upper.upper_table()
    z_km = z_m * 1e-3
    inside = np.interp(z_km, table.z_km, values)
    slope = (values[-1] - values[-2]) / (table.z_km[-1] - table.z_km[-2])
    return np.where(z_km > upper.Z_TOP_KM, values[-1] + slope * (z_km - upper.Z_TOP_KM), inside)


def standard_temperature_k(h_ft: np.ndarray) -> np.ndarray:
    """1976 temperature, K: the molecular-scale temperature of the layers below 86 km (the
    kinetic one differs by at most 0.04 %, between 80 and 86 km) and the kinetic temperature
    of the layers above (which tends to 1,000 K)."""
    z = np.asarray(h_ft, dtype=float) * M_PER_FT
    return np.where(z < _UPPER_M, _lower_layers(z)[0], upper.kinetic_temperature_k(z * 1e-3)[0])


def standard_density_slug_ft3(h_ft: np.ndarray) -> np.ndarray:
    """1976 density, slug/ft^3, to 1,000 km (tolerance.physics.upper_atmosphere above 86 km);
    above 1,000 km ln(rho) continues along its slope there."""
    z = np.asarray(h_ft, dtype=float) * M_PER_FT
    lower = _lower_layers(z)[1]
    rho = np.where(z < _UPPER_M, lower, np.exp(_upper_lookup(z, upper.upper_table().log_density)))
    return rho * SLUG_FT3_PER_KG_M3


def speed_of_sound_ft_s(h_ft: np.ndarray) -> np.ndarray:
    """(gamma R* T_M / M0)^(1/2) with the molecular-scale temperature T_M = T M0 / M, ft/s. The
    standard defines it to 86 km; above, the same formula with its kinetic temperature T and
    mean molecular weight M (the molecular weight held at its 1,000-km value above that)."""
    z = np.asarray(h_ft, dtype=float) * M_PER_FT
    table = upper.upper_table()
    weight = np.interp(z * 1e-3, table.z_km, table.molecular_weight)  # held at either end
    molecular_t = np.where(z < _UPPER_M, _lower_layers(z)[0], upper.kinetic_temperature_k(z * 1e-3)[0] * upper.M0 / weight)
    return np.sqrt(_GAMMA * _R_AIR * molecular_t) * FT_PER_M


@dataclass(frozen=True)
class ExponentialAtmosphere:
    """rho = rho_sl exp(-eta h), eta = 1 / scale height; sound speed from the 1976 temperature."""

    sea_level_density_slug_ft3: float
    scale_height_ft: float

    def density(self, h_ft: np.ndarray) -> np.ndarray:
        return self.sea_level_density_slug_ft3 * np.exp(-np.asarray(h_ft) / self.scale_height_ft)

    def inverse_scale_height(self, h_ft: np.ndarray) -> np.ndarray:
        return np.full_like(np.asarray(h_ft, dtype=float), 1.0 / self.scale_height_ft)

    speed_of_sound = staticmethod(speed_of_sound_ft_s)


@dataclass(frozen=True)
class StandardAtmosphere:
    """U.S. Standard Atmosphere 1976 to 1,000 km."""

    def density(self, h_ft: np.ndarray) -> np.ndarray:
        return standard_density_slug_ft3(h_ft)

    def inverse_scale_height(self, h_ft: np.ndarray, step_ft: float = 10.0) -> np.ndarray:
        """eta = -d ln(rho)/dh, by central difference."""
        h = np.asarray(h_ft, dtype=float)
        up, down = standard_density_slug_ft3(h + step_ft), standard_density_slug_ft3(h - step_ft)
        return -(np.log(up) - np.log(down)) / (2.0 * step_ft)

    speed_of_sound = staticmethod(speed_of_sound_ft_s)


Atmosphere = ExponentialAtmosphere | StandardAtmosphere


@dataclass(frozen=True)
class AtmosphereTable:
    """ln(rho [slug/ft^3]) and speed of sound [ft/s], shape (n_atmospheres, n_grid), at
    altitudes h0_ft + step_ft * arange(n_grid)."""

    h0_ft: float
    step_ft: float
    log_density: np.ndarray
    sound_speed: np.ndarray


def tabulate_atmosphere(atmosphere, n: int, h_lo_ft: float, h_hi_ft: float, step_ft: float = 10.0) -> AtmosphereTable:
    """Tables of an atmosphere object of tolerance.physics.atmosphere holding n atmospheres
    (array parameters of shape (n,), or none for the standard atmosphere)."""
    h = np.arange(h_lo_ft, h_hi_ft + step_ft, step_ft)[:, None]
    shape = (h.shape[0], n)
    rho = np.broadcast_to(atmosphere.density(h), shape)
    sound = np.broadcast_to(atmosphere.speed_of_sound(h), shape)
    return AtmosphereTable(float(h[0, 0]), float(step_ft), np.ascontiguousarray(np.log(rho).T),
                           np.ascontiguousarray(sound.T))  # fmt: skip


@njit(cache=True, error_model="numpy")
def grid_cell(size, h0, step, h):
    """(i, f): the interval i of altitude h on a uniform grid of `size` points (the end intervals
    extended) and the fraction f of it, h = h0 + (i + f) step."""
    cell, f = grid_position(size, h0, step, h)
    return int(cell), f


@njit(cache=True, error_model="numpy")
def grid_position(size, h0, step, h):
    """grid_cell's (i, f) with i as a float: code that a loop over vehicles vectorises (AVX2
    has no vector conversion of doubles to 64-bit integers)."""
    x = (h - h0) / step
    cell = min(max(np.floor(x), 0.0), size - 2.0)
    return cell, x - cell


@njit(cache=True, error_model="numpy")
def lerp(low, high, f):
    """The value a fraction f of the way from low to high (a cell's linear interpolation)."""
    return low + f * (high - low)


@njit(cache=True, error_model="numpy")
def on_cell(table, i, f):
    return lerp(table[i], table[i + 1], f)


@njit(cache=True, error_model="numpy")
def on_grid(table, h0, step, h):
    """Linear interpolation on a uniform altitude grid, the end intervals extended."""
    i, f = grid_cell(table.size, h0, step, h)
    return on_cell(table, i, f)


def tabulate_distinct(atmosphere, n: int, h_lo_ft: float, h_hi_ft: float) -> tuple[AtmosphereTable, np.ndarray]:
    """Tables of the distinct atmospheres among n (an atmosphere whose parameters are scalars
    or arrays of shape (n,)), and the table row of each of the n, shape (n,)."""
    params = [np.broadcast_to(np.asarray(getattr(atmosphere, f.name), dtype=float), (n,)) for f in fields(atmosphere)]
    if not params:
        return tabulate_atmosphere(atmosphere, 1, h_lo_ft, h_hi_ft), np.zeros(n, dtype=np.int64)
    _, first, index = np.unique(np.stack(params, axis=1), axis=0, return_index=True, return_inverse=True)
    distinct = replace(atmosphere, **{f.name: p[first] for f, p in zip(fields(atmosphere), params)})
    return tabulate_atmosphere(distinct, first.size, h_lo_ft, h_hi_ft), index.reshape(-1)
