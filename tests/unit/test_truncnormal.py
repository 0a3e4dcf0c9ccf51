"""A truncated normal is drawn as stated wherever it is accepted: its interval at least
MIN_TRUNCATION_WIDTH_SIGMA std wide, where scipy's inverse CDF keeps its digits; a narrower one,
whose inverse CDF returns the mean's side or values of neither end (the fuzz found a std of 3e115
on [-1, 1]: every sample at one value), is refused with the uniform it is. A probability of
crossing a field's constraint that cannot be computed is refused too, never stated as a number."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from tolerance.specs.distributions import MAX_TRUNCATION_SIGMA, MIN_TRUNCATION_WIDTH_SIGMA, TruncNormal
from tolerance.specs.loading import SpecError
from tolerance.specs.support import _crossing

U = np.linspace(0.005, 0.995, 199)


def truncnormal(centre_sigma: float, width_sigma: float, std: float = 2.0, mean: float = 5.0) -> TruncNormal:
    """The truncated normal whose interval, in std from the mean, is centred at centre_sigma and
    width_sigma wide."""
    low = mean + (centre_sigma - 0.5 * width_sigma) * std
    return TruncNormal(dist="truncnormal", mean=mean, std=std, low=low, high=low + width_sigma * std)


@settings(deadline=None)  # the first example imports scipy.stats
@given(centre=st.floats(-MAX_TRUNCATION_SIGMA + 1.0, MAX_TRUNCATION_SIGMA - 1.0),
       log_width=st.floats(math.log10(MIN_TRUNCATION_WIDTH_SIGMA) + 0.01, -3.0))  # fmt: skip
def test_an_accepted_narrow_interval_is_drawn_as_its_density_says(centre, log_width):
    """On an interval w std wide centred c std from the mean, the quantile at u departs from the
    uniform's by (c w^2 / 2) u (1 - u) std to first order (the density's slope across it), at
    most c w / 8 of the interval: scipy's inverse CDF within that, and 1e-8 of the interval."""
    dist = truncnormal(centre, 10.0**log_width)
    a, b = (dist.low - dist.mean) / dist.std, (dist.high - dist.mean) / dist.std
    w, c = b - a, 0.5 * (a + b)
    x = (dist.inverse_cdf(U) - dist.mean) / dist.std
    departure = np.abs(x - (a + U * w)) / w
    assert np.all(np.diff(x) >= 0.0) and np.all((x >= a) & (x <= b))
    assert departure.max() <= abs(c) * w / 8.0 + (1.0 + c * c) * w * w + 1e-8


@pytest.mark.parametrize("width_sigma", [1e-7, 1e-10, 1e-14])
@pytest.mark.parametrize("centre_sigma", [0.0, 3.0])
def test_a_narrower_interval_is_refused_as_the_uniform_it_is(centre_sigma, width_sigma):
    with pytest.raises(ValidationError, match="use dist: uniform with its low and high"):
        truncnormal(centre_sigma, width_sigma)


def test_the_fuzzed_std_is_refused_and_a_wide_enough_one_is_not():
    with pytest.raises(ValidationError, match="std wide"):
        TruncNormal(dist="truncnormal", mean=0.0, std=3.126880603385522e115, low=-1.0, high=1.0)
    wide = TruncNormal(dist="truncnormal", mean=0.0, std=1.0 / MIN_TRUNCATION_WIDTH_SIGMA, low=-1.0, high=1.0)
    assert np.all(np.abs(wide.inverse_cdf(U) - (-1.0 + 2.0 * U)) < 1e-8)


def test_a_crossing_probability_that_is_not_a_number_is_refused():
    with pytest.raises(SpecError, match="cannot be computed"):
        _crossing("tolerances.mass.mass_slug", "`mass.mass_slug` (truncnormal) outside (0, inf)", math.nan)
