"""Tolerance distributions: what a campaign draws for one vehicle field (the 2-D offset and the
registry of rules: tolerance.specs.tolerances).

A tolerance is keyed in the campaign by the dotted path of the field it perturbs; `dist`
picks the model. Scalar distributions perturb one field; `polar` perturbs a pair of fields
(`<key>_y_ft`, `<key>_z_ft`) through a radius and an angle. Parameters are in the unit of the
field they perturb (angles of `polar` in rad). Every constraint lives here; the sampler
(tolerance.campaign.sampling) turns the models into inverse CDFs and re-checks nothing.

The descriptions below are the schema's (`tolerance schema`): they state how a drawing's
tolerance becomes each distribution's parameters (README, "From a drawing to a campaign";
docs/physics.md, "Tolerance practice").
"""

from __future__ import annotations

import math
from typing import Annotated, Any, ClassVar, Literal, Union

import numpy as np
from pydantic import Field, model_validator
from scipy import special

from tolerance.specs.vehicle import Positive, Spec

# Truncation bounds further than this many std from the mean leave no probability to sample.
MAX_TRUNCATION_SIGMA = 30.0
# A truncation interval narrower than this many std is a uniform on it to within its width times
# its distance from the mean (in std) in density, and scipy's inverse CDF of it loses its
# digits: down to this width it is drawn within 1e-8 of the interval of what its density says
# (tests/unit/test_truncnormal.py, which fails at 1e-9); far narrower, every sample at one value.
MIN_TRUNCATION_WIDTH_SIGMA = 1e-6


# Uniforms are kept in [U_MIN, U_MAX] so that every inverse CDF is finite (tolerance.campaign.sampling).
U_MIN = 2.0**-53
U_MAX = 1.0 - 2.0**-53
ENDS = np.array([U_MIN, U_MAX])


class Distribution(Spec):
    """What every tolerance rule owns: the vehicle fields it perturbs and the columns it adds,
    its dimensions in the campaign's uniform design and in the importance sampler's
    standard-normal space, the draw from its uniforms, and its width. A new scalar distribution
    is a Scalar subclass with a `dist` literal, given to tolerance.specs.tolerances.register_distribution;
    nothing else changes."""

    correlatable: ClassVar[bool] = True  # takes part in the Gaussian copula (one uniform dimension)
    varies: ClassVar[bool] = True  # draws more than one value: a sample, not a constant

    def fields(self, key: str) -> tuple[str, ...]:
        """The vehicle fields the rule `key` perturbs."""
        return (key,)

    def columns(self, key: str) -> tuple[str, ...]:
        """Its sampled columns (tolerance.campaign.sampling.sample_columns), in their order."""
        return self.fields(key)

    def uniform_labels(self, key: str) -> tuple[str, ...]:
        """Labels of the campaign's uniform dimensions this tolerance draws."""
        return (key,)

    def normal_labels(self, key: str) -> tuple[str, ...]:
        """Labels of its coordinates in the importance sampler's standard-normal space."""
        return (key,)

    def binned_column(self, key: str) -> str:
        """The sampled column a table path `key` bins."""
        return key


class Scalar(Distribution):
    """A distribution of one field: one uniform dimension of the campaign's design, and one
    standard-normal coordinate of the importance sampler's space, u = Phi(z). A subclass gives
    its scipy.stats distribution (`frozen`), its `support` and, when it has one, its
    `width_field`; the inverse CDF, log-tails and width scaling follow."""

    width_field: ClassVar[str | None] = None  # the parameter a width scaling multiplies

    @staticmethod
    def uniforms_of_normal(z: np.ndarray) -> np.ndarray:
        """The sampling-space transform: the design uniforms (n, 1) of standard-normal points z
        (n, 1), u = Phi(z). A bounded distribution's two ends are distinct values, sent to
        z = -inf and +inf; nothing wraps round."""
        return special.ndtr(z)

    def frozen(self):
        """The scipy.stats frozen distribution (scipy.stats imported only when asked: validating
        most campaigns needs none of it, a second to import)."""
        raise TypeError(f"not a scalar distribution with a density: {self!r}")

    def support(self) -> tuple[float, bool, float, bool]:
        """(low, low_attained, high, high_attained): the closure of the values the distribution
        takes, and whether each end is itself taken (a lognormal never reaches 0)."""
        return -math.inf, False, math.inf, False

    def inverse_cdf(self, u: np.ndarray) -> np.ndarray:
        """Values at probabilities `u` (n,) in (0, 1): the quantile function, float64 (n,), in
        the unit of the perturbed field."""
        return self.frozen().ppf(np.asarray(u, dtype=float))

    def log_beyond(self, x: float | np.ndarray, above: bool) -> np.ndarray:
        """ln P(X > x) (above) or ln P(X < x), X as the sampler draws it; logs, so that far
        tails do not underflow."""
        x = np.asarray(x, dtype=float)
        frozen = self.frozen()
        return frozen.logsf(x) if above else frozen.logcdf(x)

    def log_density(self, x: np.ndarray) -> np.ndarray:
        """ln f(x) of values x (n,)."""
        return self.frozen().logpdf(x)

    @classmethod
    def scale_rule(cls, rule: dict[str, Any], s: float) -> dict[str, Any] | None:
        """The rule (its fields as a dict) with its width multiplied by s; None when it has no width."""
        return None if cls.width_field is None else {**rule, cls.width_field: rule[cls.width_field] * s}

    def draw(self, key: str, u: np.ndarray) -> dict[str, np.ndarray]:
        """Its sampled columns of its design uniforms u (n, 1)."""
        return {key: self.inverse_cdf(u[:, 0])}

    def parts(self, key: str) -> list[tuple[str, Scalar]]:
        """(sampled column, scalar distribution) of each drawn part."""
        return [(key, self)]

    def field_distributions(self, key: str) -> list[tuple[str, Scalar | None]]:
        """(vehicle field, the distribution its values follow, None when not one scalar)."""
        return [(key, self)]

    def extreme_values(self, key: str) -> list[dict[str, float]]:
        """{field: value} of each extreme vehicle of this tolerance alone: its ends."""
        return [{key: value} for value in self.inverse_cdf(ENDS)]


class Fixed(Scalar):
    """A constant: the field takes `value` in every sample."""

    dist: Literal["fixed"]
    value: float = Field(description="the field's value in every sample, in the field's unit")

    varies: ClassVar[bool] = False

    def support(self) -> tuple[float, bool, float, bool]:
        return self.value, True, self.value, True

    def inverse_cdf(self, u: np.ndarray) -> np.ndarray:
        return np.full(np.shape(u), self.value)

    def log_beyond(self, x: float | np.ndarray, above: bool) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        return np.where(self.value > x if above else self.value < x, 0.0, -math.inf)


class Normal(Scalar):
    """A normal dispersion about `mean`. A drawing's +-x is read as 3 sigma unless the drawing
    says otherwise: std = x/3 (99.73 % of parts within +-x)."""

    dist: Literal["normal"]
    mean: float = Field(description="mean, in the field's unit (the nominal value)")
    std: Positive = Field(
        description="standard deviation sigma (> 0), in the field's unit; a drawing's +-x at 3 sigma gives "
        "std = x/3; use `fixed` for a constant"
    )

    width_field: ClassVar[str] = "std"

    def frozen(self):
        from scipy import stats

        return stats.norm(self.mean, self.std)


class Bounded(Scalar):
    """A scalar drawn within [low, high] (the subclass's fields), both ends taken."""

    def support(self) -> tuple[float, bool, float, bool]:
        return self.low, True, self.high, True

    def inverse_cdf(self, u: np.ndarray) -> np.ndarray:
        return np.clip(super().inverse_cdf(u), self.low, self.high)


class TruncNormal(Bounded):
    """A normal(mean, std) restricted to [low, high] (mean may lie outside the interval): for
    parts screened by inspection (nothing outside the limits flies) or a quantity held within
    hard bounds. Do not truncate only to cut the tails: they carry the rare failures."""

    dist: Literal["truncnormal"]
    mean: float = Field(description="mean of the untruncated normal, in the field's unit")
    std: Positive = Field(description="standard deviation of the untruncated normal (x/3 for a drawing's +-x)")
    low: float = Field(description="lowest value drawn, in the field's unit")
    high: float = Field(description="highest value drawn, in the field's unit")

    @model_validator(mode="after")
    def _interval(self) -> TruncNormal:
        if self.low >= self.high:
            raise ValueError(f"low must be below high (low = {self.low}, high = {self.high})")
        a, b = (self.low - self.mean) / self.std, (self.high - self.mean) / self.std
        if a > MAX_TRUNCATION_SIGMA or b < -MAX_TRUNCATION_SIGMA:
            raise ValueError(
                f"[low, high] = [{self.low}, {self.high}] lies more than {MAX_TRUNCATION_SIGMA:g} std "
                f"from the mean {self.mean}: it holds no probability to sample"
            )
        if b - a < MIN_TRUNCATION_WIDTH_SIGMA:  # short enough to be shown whole (tolerance.specs.loading)
            raise ValueError(f"[low, high] is only {b - a:.2g} std wide (below {MIN_TRUNCATION_WIDTH_SIGMA:g}): a uniform "
                             "there; use dist: uniform with its low and high")  # fmt: skip
        return self

    width_field: ClassVar[str] = "std"  # the bounds stay

    def frozen(self):
        from scipy import stats

        a, b = (self.low - self.mean) / self.std, (self.high - self.mean) / self.std
        return stats.truncnorm(a, b, loc=self.mean, scale=self.std)


class Uniform(Bounded):
    """Equally likely anywhere in [low, high]: for a quantity known only to lie within limits."""

    dist: Literal["uniform"]
    low: float = Field(description="lower end, in the field's unit")
    high: float = Field(description="upper end, in the field's unit")

    @model_validator(mode="after")
    def _interval(self) -> Uniform:
        if self.low >= self.high:
            raise ValueError(f"low must be below high (low = {self.low}, high = {self.high})")
        return self

    def frozen(self):
        from scipy import stats

        return stats.uniform(self.low, self.high - self.low)

    @classmethod
    def scale_rule(cls, rule: dict[str, Any], s: float) -> dict[str, Any]:
        """The half-width about the centre scaled."""
        centre, half = 0.5 * (rule["low"] + rule["high"]), 0.5 * (rule["high"] - rule["low"])
        return {**rule, "low": centre - s * half, "high": centre + s * half}


class LogNormal(Scalar):
    """exp of a normal: `median` = exp(mu), `sigma` the std of ln(x). For positive quantities
    (mass, inertias, area): never <= 0, and a +-x % tolerance is a relative one."""

    dist: Literal["lognormal"]
    median: Positive = Field(description="median, in the field's unit (the nominal value)")
    sigma: Positive = Field(
        description="standard deviation of ln(x), about the relative std; a drawing's +-x % at 3 sigma "
        "gives sigma = ln(1 + x/100)/3"
    )

    width_field: ClassVar[str] = "sigma"

    def frozen(self):
        from scipy import stats

        return stats.lognorm(s=self.sigma, scale=self.median)

    def support(self) -> tuple[float, bool, float, bool]:
        return 0.0, False, math.inf, False


class Rayleigh(Scalar):
    """Magnitude of a 2-D offset whose two components are independent normal(0, scale): the
    radius of a c.g. offset or a misalignment (docs/physics.md, Tolerance practice). Its CDF is
    1 - exp(-r^2 / (2 scale^2)), 0.9973 at r = 3.44 scale; its mean is 1.25 scale."""

    dist: Literal["rayleigh"]
    scale: Positive = Field(
        description="sigma per axis, in the field's unit -- not the tolerance itself: a radial tolerance T "
        "met by 99.73 % of parts gives scale = T/3.44"
    )

    width_field: ClassVar[str] = "scale"

    def frozen(self):
        from scipy import stats

        return stats.rayleigh(scale=self.scale)

    def support(self) -> tuple[float, bool, float, bool]:
        return 0.0, False, math.inf, False


SCALARS: list[type[Scalar]] = [Fixed, Normal, TruncNormal, Uniform, LogNormal, Rayleigh]
ScalarDist = Annotated[Union[tuple(SCALARS)], Field(discriminator="dist")]


def describe(dist: Spec) -> str:
    """A distribution in one line, e.g. 'normal(mean=0, std=0.00015)'; a polar's radius and
    angle nested."""
    params = (f"{k}={describe(v) if isinstance(v, Spec) else format(v, 'g')}" for k, v in dist if k != "dist")
    return f"{dist.dist}({', '.join(params)})"


def full_turn() -> Uniform:
    return Uniform(dist="uniform", low=0.0, high=2.0 * math.pi)
