"""Atmospheres against the 1976 standard's own table and the exponential model's definition."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tolerance.physics.atmosphere import (
    ExponentialAtmosphere,
    StandardAtmosphere,
    speed_of_sound_ft_s,
    standard_density_slug_ft3,
    standard_temperature_k,
)
from tolerance.units import FT_PER_M, SLUG_FT3_PER_KG_M3

# U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562), layer bases: geopotential altitude (m),
# temperature (K), pressure (Pa), as published.
BASES = [
    (0.0, 288.15, 101325.0),
    (11000.0, 216.65, 22632.06),
    (20000.0, 216.65, 5474.889),
    (32000.0, 228.65, 868.0187),
    (47000.0, 270.65, 110.9063),
    (51000.0, 270.65, 66.93887),
    (71000.0, 214.65, 3.956420),
    (84852.0, 186.946, 0.3733836),
]
R0, R_AIR = 6356766.0, 8314.32 / 28.9644  # the standard's R* / M0


@pytest.mark.parametrize("geopotential_m, temp, pressure", BASES)
def test_us1976_layer_bases(geopotential_m, temp, pressure):
    z_m = R0 * geopotential_m / (R0 - geopotential_m)  # geometric altitude of the base
    h_ft = z_m * FT_PER_M
    assert standard_temperature_k(h_ft) == pytest.approx(temp, abs=1e-6)
    assert standard_density_slug_ft3(h_ft) / SLUG_FT3_PER_KG_M3 == pytest.approx(pressure / (R_AIR * temp), rel=2e-6)


def test_sea_level_sound_speed_and_density():
    assert speed_of_sound_ft_s(0.0) == pytest.approx(340.294 * FT_PER_M, rel=1e-5)
    assert standard_density_slug_ft3(0.0) == pytest.approx(0.0023769, rel=1e-4)


@given(st.floats(0.0, 600000.0), st.floats(1.0, 5000.0))
def test_us1976_density_decreases_and_is_continuous(h, dh):
    lo, hi = standard_density_slug_ft3(np.array([h, h + dh]))
    assert hi < lo


def test_us1976_tail_continuous_at_86_km():
    top = 86000.0 * FT_PER_M
    below, above = standard_density_slug_ft3(np.array([top - 1e-3, top + 1e-3]))
    assert above == pytest.approx(below, rel=1e-6)
    z = top + 5000.0
    eta = StandardAtmosphere().inverse_scale_height(np.array([z]))
    # isothermal tail in geopotential altitude: d(geopotential)/dz = (r0 / (r0 + z))^2
    shrink = (R0 / (R0 + z / FT_PER_M)) ** 2
    assert eta[0] == pytest.approx(9.80665 / (R_AIR * 186.946) / FT_PER_M * shrink, rel=1e-6)


def test_exponential_definition():
    atm = ExponentialAtmosphere(0.0023769, 23500.0)
    assert atm.density(0.0) == 0.0023769
    assert atm.density(23500.0) == pytest.approx(0.0023769 / np.e, rel=1e-14)
    assert np.all(atm.inverse_scale_height(np.array([0.0, 1e5])) == 1 / 23500.0)


def test_standard_scale_height_matches_numerical_log_slope():
    h = np.array([20000.0, 35000.0, 150000.0])
    eta = StandardAtmosphere().inverse_scale_height(h)
    slope = -(np.log(standard_density_slug_ft3(h + 1.0)) - np.log(standard_density_slug_ft3(h - 1.0))) / 2.0
    assert np.allclose(eta, slope, rtol=1e-4)
