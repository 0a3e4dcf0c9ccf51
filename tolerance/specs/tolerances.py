"""A campaign's tolerance rules: the scalar distributions (tolerance.specs.distributions), the
polar offset over two fields, the `Tolerance` union a campaign validates, and the registry a
new distribution joins (register_distribution) without any other file changing."""

from __future__ import annotations

import math
from typing import Annotated, Any, ClassVar, Literal, Union, get_args, get_origin

import numpy as np
from pydantic import Field, field_validator
from scipy import special

from tolerance.specs.distributions import ENDS, SCALARS, U_MAX, U_MIN, Distribution, Scalar, ScalarDist, Uniform, full_turn
from tolerance.specs.vehicle import Spec

# The unit of a polar key's fields where it is not ft: a tilt is an angle.
POLAR_UNITS = {"asymmetry.principal_axis_tilt": "rad"}


class Polar(Distribution):
    """A 2-D offset: y = r cos(angle), z = r sin(angle), with r and angle independent.

    The rule key `k` perturbs the fields `k_y_<unit>` and `k_z_<unit>`, the unit ft unless
    POLAR_UNITS says otherwise (`asymmetry.cg_offset` -> `asymmetry.cg_offset_y_ft`, `_z_ft`;
    `asymmetry.principal_axis_tilt` -> `asymmetry.principal_axis_tilt_y_rad`, `_z_rad`); the
    angle is measured from +y toward +z, in rad.
    """

    dist: Literal["polar"]
    correlatable: ClassVar[bool] = False  # two dimensions, drawn independently
    radius: ScalarDist = Field(description="magnitude, in the unit of the fields (>= 0); usually rayleigh")
    angle: ScalarDist = Field(default_factory=full_turn, description="rad; default uniform on [0, 2 pi)")

    @field_validator("radius")
    @classmethod
    def _not_negative(cls, radius: Any) -> Any:
        if radius.support()[0] < 0:
            raise ValueError(
                f"a radius must not be negative, and a `{radius.dist}` radius can be "
                f"(lowest value {radius.support()[0]}); use rayleigh, lognormal, or bounds >= 0"
            )
        return radius

    @staticmethod
    def fields(key: str) -> tuple[str, str]:
        """The vehicle fields a polar rule `key` perturbs: (y, z)."""
        unit = POLAR_UNITS.get(key, "ft")
        return f"{key}_y_{unit}", f"{key}_z_{unit}"

    @staticmethod
    def info_columns(key: str) -> tuple[str, str]:
        """The sampled columns that are not vehicle fields: (radius, angle in rad)."""
        return f"{key}.radius", f"{key}.angle_rad"

    def uniform_labels(self, key: str) -> tuple[str, ...]:
        """Labels of the campaign's uniform dimensions this tolerance draws: radius, angle."""
        return self.info_columns(key)

    @property
    def periodic(self) -> bool:
        """The angle is uniform over a full turn: its two ends are one direction."""
        return isinstance(self.angle, Uniform) and math.isclose(self.angle.high - self.angle.low, 2 * math.pi, abs_tol=1e-12)

    def normal_labels(self, key: str) -> tuple[str, ...]:
        """Labels of its coordinates in the importance sampler's standard-normal space: a 2-D
        point (y, z) when the angle is periodic, else the radius's and the angle's normal scores."""
        return (f"{key}.normal_y", f"{key}.normal_z") if self.periodic else self.info_columns(key)

    def uniforms_of_normal(self, z: np.ndarray) -> np.ndarray:
        """The sampling-space transform: the design uniforms (radius, angle), shape (n, 2), of
        standard-normal points z (n, 2).

        With a periodic angle z is a 2-D point whose direction is the offset's and whose radius
        is the radius's normal score: u_radius = 1 - exp(-|z|^2/2) (the CDF of |z|, a Rayleigh
        of scale 1, so a Rayleigh radius is exactly `scale` |z| and the offset is `scale` z),
        u_angle = the direction's share of the turn from the angle's `low`. The density is the
        standard normal everywhere in the plane: the angle's wrap at low/high is no boundary
        there (an angle through Phi^-1 would send its two sides to z = -inf and +inf).
        Otherwise each coordinate is Phi^-1 of its own uniform, as for a scalar."""
        if not self.periodic:
            return special.ndtr(z)
        radius_u = -np.expm1(-0.5 * (z[:, 0] ** 2 + z[:, 1] ** 2))
        turn = 2 * math.pi
        angle_u = np.mod(np.arctan2(z[:, 1], z[:, 0]) - self.angle.low, turn) / turn
        return np.column_stack([radius_u, angle_u])

    def columns(self, key: str) -> tuple[str, ...]:
        return self.fields(key) + self.info_columns(key)

    def binned_column(self, key: str) -> str:
        """A polar key bins its radius."""
        return self.info_columns(key)[0]

    def draw(self, key: str, u: np.ndarray) -> dict[str, np.ndarray]:
        """y = r cos(angle), z = r sin(angle), then the radius and angle, of uniforms (n, 2)."""
        radius, angle = self.radius.inverse_cdf(u[:, 0]), self.angle.inverse_cdf(u[:, 1])
        (y, z), (r_column, angle_column) = self.fields(key), self.info_columns(key)
        return {y: radius * np.cos(angle), z: radius * np.sin(angle), r_column: radius, angle_column: angle}

    def parts(self, key: str) -> list[tuple[str, Scalar]]:
        return list(zip(self.info_columns(key), (self.radius, self.angle)))

    def field_distributions(self, key: str) -> list[tuple[str, Scalar | None]]:
        return [(field, None) for field in self.fields(key)]

    def extreme_values(self, key: str) -> list[dict[str, float]]:
        """At its largest radius in five directions (the angle's quantiles), and at its smallest."""
        low, high = self.radius.inverse_cdf(ENDS)
        y, z = self.fields(key)
        angles = self.angle.inverse_cdf(ANGLE_QUANTILES)
        return [{y: radius * np.cos(angle), z: radius * np.sin(angle)} for radius, angle in [(high, a) for a in angles] + [(low, 0.0)]]

    @classmethod
    def scale_rule(cls, rule: dict[str, Any], s: float) -> dict[str, Any] | None:
        """Its radius's width scaled."""
        radius = DISTRIBUTIONS[rule["radius"]["dist"]].scale_rule(rule["radius"], s)
        return None if radius is None else {**rule, "radius": radius}


ANGLE_QUANTILES = np.array([U_MIN, 0.25, 0.5, 0.75, U_MAX])
Tolerance = Annotated[Union[(*SCALARS, Polar)], Field(discriminator="dist")]
# dist name -> class, every rule a campaign can give (register_distribution adds to it)
DISTRIBUTIONS: dict[str, type[Distribution]] = {get_args(c.model_fields["dist"].annotation)[0]: c for c in (*SCALARS, Polar)}
# Spec classes with a field of a distribution (rebuilt when one is registered): Polar, then the campaign.
_HOLDERS: list[type[Spec]] = [Polar]


def holds_distributions(model: type[Spec]) -> type[Spec]:
    """Mark a Spec class whose fields take tolerance rules (ScalarDist or Tolerance): it is
    rebuilt to accept a distribution registered later."""
    _HOLDERS.append(model)
    return model


def register_distribution(cls: type[Scalar]) -> type[Scalar]:
    """Add a scalar distribution class (a `dist` literal, `frozen`, `support`, and `width_field`
    or `scale_rule` when it has a width) to every campaign rule, a polar radius and angle too."""
    (name,) = get_args(cls.model_fields["dist"].annotation)
    DISTRIBUTIONS[name] = cls
    SCALARS[:] = [c for c in SCALARS if c.model_fields["dist"].annotation != cls.model_fields["dist"].annotation] + [cls]
    _rebuild()
    return cls


def unregister_distribution(name: str) -> None:
    """Remove a distribution added by register_distribution."""
    cls = DISTRIBUTIONS.pop(name)
    SCALARS.remove(cls)
    _rebuild()


def _rebuild() -> None:
    for model in _HOLDERS:
        for info in model.__pydantic_fields__.values():
            info.annotation = _widened(info.annotation)
        model.model_rebuild(force=True)


def _widened(annotation: Any) -> Any:
    """`annotation` with every union of distribution classes replaced by today's (the scalars,
    and Polar where it had it)."""
    origin, args = get_origin(annotation), get_args(annotation)
    if origin is Annotated:
        return Annotated[(_widened(args[0]), *annotation.__metadata__)]
    if origin is Union and all(isinstance(a, type) and issubclass(a, Distribution) for a in args):
        return Union[(*SCALARS, *([Polar] if Polar in args else []))]
    if origin in (dict, list):
        return origin[tuple(_widened(a) for a in args)]
    return annotation
