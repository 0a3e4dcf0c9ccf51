"""The campaign: which vehicle, which tolerances, how many samples, what to tabulate and gate.

A campaign file names a vehicle config (relative to itself), optional `set` overrides of that
vehicle, and tolerances keyed by the dotted path of the field they perturb (see
tolerance.specs.distributions). Everything a user can get wrong is checked here, on the
fields; tolerance.specs.support checks the paths and the tolerances' ranges against the
vehicle, tolerance.specs.campaign_file reads the file, and tolerance.models.campaigns'
`load_campaign` does both with the models' checks.
"""

from __future__ import annotations

import re
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, ValidationInfo, field_validator, model_validator

from tolerance.specs.distributions import Fixed, LogNormal, Normal, Rayleigh, ScalarDist, TruncNormal, Uniform
from tolerance.specs.tolerances import Polar, Tolerance, holds_distributions
from tolerance.specs.external import EXTERNAL_MODEL, ExternalModelSpec
from tolerance.specs.methods import METHODS, MONTE_CARLO, method_of
from tolerance.specs.vehicle import Name, Spec

__all__ = [
    "SEED_BLOCK", "CampaignSpec", "Correlation", "Fixed", "Gate", "Importance", "LogNormal", "Normal", "Polar",
    "Models", "Rayleigh", "ScalarDist", "TableSpec", "Tolerance", "TruncNormal", "Uniform",
]  # fmt: skip

# Samples are drawn in blocks of this many, block b from SeedSequence(seed).spawn child b:
# any chunking into multiples of it gives the same samples (tolerance.campaign.sampling).
SEED_BLOCK = 4096
SAMPLE_ID = "sample_id"
MAX_SOBOL_SAMPLES = 2**30  # scipy's Sobol with its default 30 bits
# Largest asymmetry of a "symmetric" correlation matrix written by hand (rounding only).
SYMMETRY_TOLERANCE = 1e-12

# Numeric per-vehicle figures of the outcome table (tolerance.models.outcome) that a limit can bound.
LIMITABLE = ("max_load_factor_g", "delta_p_max_q_rad_s", "p_max_q_rad_s", "ratio_max_q", "dwell_s")
DOTTED_PATH = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z0-9_]+)*")


def _check_path(path: str, what: str) -> str:
    if not DOTTED_PATH.fullmatch(path):
        raise ValueError(f"{what} {path!r} is not a dotted path of field names (e.g. asymmetry.cn0)")
    return path


class Correlation(Spec):
    """Correlation of scalar tolerances through a Gaussian copula: the normal scores
    Phi^-1(F(x)) of the listed tolerances have correlation `matrix` (rows in `paths` order)."""

    paths: list[str] = Field(min_length=2, description="scalar tolerance keys")
    matrix: list[list[float]]

    @model_validator(mode="after")
    def _valid_matrix(self) -> Correlation:
        k = len(self.paths)
        if len(set(self.paths)) != k:
            raise ValueError(f"paths must be distinct, got {self.paths}")
        if len(self.matrix) != k or any(len(row) != k for row in self.matrix):
            shape = f"{len(self.matrix)} rows of lengths {[len(r) for r in self.matrix]}"
            raise ValueError(f"matrix must be {k} x {k} (one row and column per path), got {shape}")
        r = np.array(self.matrix)
        if np.any(np.diag(r) != 1.0):
            raise ValueError(f"matrix must have a unit diagonal, got {np.diag(r).tolist()}")
        i, j = np.unravel_index(np.argmax(np.abs(r - r.T)), r.shape)
        if abs(r[i, j] - r[j, i]) > SYMMETRY_TOLERANCE:
            raise ValueError(f"matrix must be symmetric: matrix[{i}][{j}] = {r[i, j]} but matrix[{j}][{i}] = {r[j, i]}")
        if np.any(np.abs(r) > 1):
            raise ValueError("matrix entries must lie in [-1, 1]")
        smallest = np.linalg.eigvalsh(r).min()
        if smallest <= 1e-10:
            raise ValueError(
                f"matrix must be positive definite (smallest eigenvalue {smallest:.3g}); "
                "correlations of +-1 mean one tolerance drives the other: sample it once"
            )
        return self

    @property
    def cholesky(self) -> np.ndarray:
        """Lower-triangular L with L L^T = matrix, shape (k, k)."""
        return np.linalg.cholesky(np.array(self.matrix))


class Models(Spec):
    """Which roll model runs on every sample (the screen) and at which fidelity the probability
    is reported (the truth, run on `truth_samples` of them; tolerance.campaign.multifidelity).
    Names are those of the model registry (tolerance.models), checked by tolerance.models.campaigns.check_against_vehicle;
    `external` describes the simulation that the name `external` runs (docs/external-models.md),
    its `folder` relative to the campaign file (load_campaign makes it absolute)."""

    screen: str = Field("linear", min_length=1, description="model run on every sample (analytical | linear | sixdof)")
    truth: str | None = Field(
        None, min_length=1, description="model the probability is reported at, or null: the screen's probability is the answer"
    )
    truth_samples: Annotated[int, Field(ge=0)] | Literal["auto"] = Field(
        1000, description="budget of truth runs; 0: screen only; auto: in rounds until the gate's question is decided"
    )
    max_truth_samples: int = Field(20_000, ge=1, description="truth runs at most with truth_samples: auto")
    external: ExternalModelSpec | None = Field(None, description=f"your simulation, when screen or truth is `{EXTERNAL_MODEL}`")

    @model_validator(mode="after")
    def _distinct(self) -> Models:
        if self.truth == self.screen:
            raise ValueError(f"truth is the screen model ({self.screen!r}); for a screen-only campaign set truth: null")
        return self

    @field_validator("truth_samples", mode="before")
    @classmethod
    def _count_or_auto(cls, value: Any) -> Any:
        if isinstance(value, str) and value != "auto" or isinstance(value, (int, float)) and value < 0:
            raise ValueError("truth_samples is a number of truth runs (0 or more) or auto")
        return value

    @model_validator(mode="after")
    def _auto_has_a_truth(self) -> Models:
        if self.truth_samples == "auto" and self.truth is None:
            raise ValueError("truth_samples: auto sizes the truth runs, but models.truth is null: name a truth model (e.g. sixdof)")
        return self

    @model_validator(mode="after")
    def _external_described(self) -> Models:
        named = [field for field in ("screen", "truth") if getattr(self, field) == EXTERNAL_MODEL]
        if named and self.external is None:
            raise ValueError(
                f"{named[0]} is `{EXTERNAL_MODEL}`, your own simulation: describe it in `models.external` "
                "(command, returns, timeout_s, chunk_size, jobs; docs/external-models.md)"
            )
        return self

    @property
    def truth_model(self) -> str | None:
        """The truth model when the campaign runs one (a name and a budget), else None."""
        return self.truth if self.truth is not None and (self.auto or self.truth_samples > 0) else None

    @property
    def auto(self) -> bool:
        """The truth runs go in rounds until the gate's question is decided (tolerance.campaign.sequential)."""
        return self.truth_samples == "auto"

    @property
    def truth_budget(self) -> int:
        """The most truth runs the campaign can make: truth_samples, or max_truth_samples with auto."""
        return self.max_truth_samples if self.auto else self.truth_samples


class TableSpec(Spec):
    """A probability table binned by one or two sampled quantities (quantile bins of the samples)."""

    by: tuple[str] | tuple[str, str] = Field(
        description="one or two tolerance keys (a polar key bins its radius) or sampled columns"
    )
    bins: int = Field(10, gt=0, description="bins per path (a 2-path table has bins**2 cells)")

    @field_validator("by", mode="before", json_schema_input_type=str | tuple[str] | tuple[str, str])
    @classmethod
    def _one_or_two(cls, by: Any) -> Any:
        by = [by] if isinstance(by, str) else by
        if isinstance(by, (list, tuple)):
            if not all(isinstance(path, str) for path in by):
                raise ValueError(f"by must be a path or a list of one or two paths, got {by!r}")
            if not 1 <= len(by) <= 2:
                raise ValueError(f"by must list one or two paths, got {len(by)}")
            if len(set(by)) != len(by):
                raise ValueError(f"by must list distinct paths, got {list(by)}")
        return by

    @property
    def name(self) -> str:
        """The table's label in the output: 'a.b' or 'a.b x c.d'."""
        return " x ".join(self.by)


class Importance(Spec):
    """Settings of `method: importance`: cross-entropy levels, then the final weighted estimate
    (tolerance.campaign.importance)."""

    runs_per_level: int = Field(4096, ge=100, description="model runs per cross-entropy level")
    elite_fraction: float = Field(0.1, gt=0, lt=0.5, description="share of a level's samples the next proposal is fitted to")
    max_levels: int = Field(10, ge=1, le=50, description="cross-entropy levels at most")
    final_runs: int = Field(40960, ge=2 * SEED_BLOCK, description="model runs of the final estimate at most")
    target_cv: float | None = Field(0.1, gt=0, lt=1, description="stop the final estimate at this CV; null: all final_runs")
    defensive: float = Field(0.05, gt=0, lt=1, description="share of the proposal drawn from the nominal distribution")
    components: int = Field(1, ge=1, le=8, description="components of the proposal's mixture at most (each needs 20 effective elite samples)")
    dof: float | None = Field(3.0, ge=1, description="degrees of freedom of the proposal's Student t components; null: Gaussian")
    model: Literal["screen", "truth"] = Field("screen", description="which of the campaign's models is sampled")


class Gate(Spec):
    """The CI gate: pass when the upper confidence bound of P(lock-in) is below the limit."""

    max_lockin_probability: float = Field(
        1e-3, gt=0, lt=1, description="P: the largest acceptable probability of persistent lock-in"
    )
    confidence: float = Field(0.95, gt=0, lt=1, description="also the confidence of every table's bounds")


class CampaignSpec(Spec):
    """A Monte Carlo campaign, as in configs/baseline-tolerances.yaml.

    Sampled values replace the vehicle's values (after `set`) for the perturbed fields; the
    order of `tolerances` fixes which uniform dimension each one draws, so reordering them
    changes the samples.
    """

    name: Name = "campaign"
    vehicle: str = Field(min_length=1, description="vehicle config file, relative to the campaign file")
    set: dict[str, float] = Field(default_factory=dict, description="vehicle field (dotted path) -> value")
    samples: int = Field(gt=0)
    seed: int = Field(ge=0)
    design: Literal["random", "lhs", "sobol"] = "random"
    chunk_size: int = Field(5 * SEED_BLOCK, gt=0, description=f"vehicles per chunk, a multiple of {SEED_BLOCK}")
    tolerances: dict[str, Tolerance] = Field(
        min_length=1,
        description="field path (or polar key) -> distribution, parameters in the field's unit. From a drawing: "
        "+-x as 3 sigma (normal std = x/3), a 99.73 % radial tolerance T as rayleigh scale = T/3.44, "
        "lognormal for positive quantities (README, 'From a drawing to a campaign'; docs/physics.md)",
    )
    correlation: Correlation | None = None
    models: Models = Field(default_factory=Models)
    method: str = Field(
        MONTE_CARLO, description="; ".join(f"{name}: {m.description}" for name, m in METHODS.items()),
        json_schema_extra=lambda schema: schema.update(enum=list(METHODS)),
    )
    importance: Importance = Field(default_factory=Importance)
    limits: dict[str, float] = Field(default_factory=dict, description="outcome column -> threshold; event: value > threshold")
    tables: list[TableSpec] = Field(default_factory=list)
    gate: Gate = Field(default_factory=Gate)

    @field_validator("method")
    @classmethod
    def _known_method(cls, method: str) -> str:
        if method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
        return method

    @field_validator("set")
    @classmethod
    def _set_paths(cls, values: dict[str, float]) -> dict[str, float]:
        for path in values:
            _check_path(path, "set path")
        return values

    @field_validator("design")
    @classmethod
    def _sobol_size(cls, design: str, info: ValidationInfo) -> str:
        samples = info.data.get("samples")
        if design == "sobol" and samples is not None and samples > MAX_SOBOL_SAMPLES:
            raise ValueError(f"sobol draws at most 2**30 = {MAX_SOBOL_SAMPLES} samples, got samples = {samples}")
        return design

    @field_validator("chunk_size")
    @classmethod
    def _whole_blocks(cls, size: int) -> int:
        if size % SEED_BLOCK:
            raise ValueError(
                f"chunk_size must be a multiple of the seed block {SEED_BLOCK} "
                f"(e.g. {max(1, round(size / SEED_BLOCK)) * SEED_BLOCK})"
            )
        return size

    @field_validator("tolerances")
    @classmethod
    def _distinct_columns(cls, tolerances: dict[str, Any]) -> dict[str, Any]:
        owner: dict[str, str] = {SAMPLE_ID: "(the sample id)"}
        for key, dist in tolerances.items():
            _check_path(key, "tolerance key")
            for column in dist.columns(key):
                if column in owner:
                    raise ValueError(f"`{column}` is perturbed by both `{owner[column]}` and `{key}`")
                owner[column] = key
        return tolerances

    @field_validator("correlation")
    @classmethod
    def _scalar_paths(cls, correlation: Correlation | None, info: ValidationInfo) -> Correlation | None:
        tolerances = info.data.get("tolerances")
        if correlation is None or tolerances is None:
            return correlation
        for path in correlation.paths:
            if path not in tolerances:
                raise ValueError(f"paths: `{path}` is not a tolerance key (keys: {', '.join(tolerances)})")
            if not tolerances[path].correlatable:
                raise ValueError(f"paths: `{path}` is a {tolerances[path].dist} tolerance; only scalar tolerances can be correlated")
        return correlation

    @model_validator(mode="before")
    @classmethod
    def _no_sixdof_section(cls, data: Any) -> Any:
        if isinstance(data, dict) and "sixdof" in data:
            raise ValueError("the `sixdof` section is now `models: {screen: analytical, truth: sixdof, truth_samples: 200}`")
        return data

    @field_validator("models")
    @classmethod
    def _budget_fits(cls, models: Models, info: ValidationInfo) -> Models:
        samples = info.data.get("samples")
        if samples is not None and models.truth is not None and not models.auto and models.truth_samples > samples:
            raise ValueError(f"truth_samples ({models.truth_samples}) cannot exceed the campaign's samples ({samples})")
        return models

    @model_validator(mode="after")
    def _auto_can_decide(self) -> CampaignSpec:
        """truth_samples: auto whose cap (or samples) is below the fewest runs that could pass."""
        from tolerance.specs.budget import fewest_auto_runs

        if not self.models.auto or method_of(self).truth_model(self) is None:  # importance sampling makes no truth runs
            return self
        need, cap = fewest_auto_runs(self.gate.max_lockin_probability, self.gate.confidence), min(self.models.max_truth_samples, self.samples)
        if cap < need:  # short: error messages are cut at 120 characters
            field = "max_truth_samples" if self.models.max_truth_samples <= self.samples else "samples"
            raise ValueError(f"auto needs {need:,} truth runs for P < {self.gate.max_lockin_probability:g}; {field} is {cap:,}: "
                             "raise it or use importance.model: truth")
        return self

    @field_validator("importance")
    @classmethod
    def _sampled_model(cls, importance: Importance, info: ValidationInfo) -> Importance:
        models = info.data.get("models")
        if importance.model == "truth" and models is not None and models.truth is None:
            raise ValueError("model: truth, but the campaign has no truth model (models.truth is null); use screen")
        return importance

    @field_validator("limits")
    @classmethod
    def _limit_names(cls, limits: dict[str, float]) -> dict[str, float]:
        for name in limits:
            if name not in LIMITABLE:
                raise ValueError(f"{name!r} is not a per-vehicle figure that can take a limit; one of: {', '.join(LIMITABLE)}")
        return limits

    @field_validator("tables")
    @classmethod
    def _sampled_paths(cls, tables: list[TableSpec], info: ValidationInfo) -> list[TableSpec]:
        tolerances = info.data.get("tolerances")
        if tolerances is None:
            return tables
        columns = _sampled_columns(tolerances)
        samples = info.data.get("samples")
        for i, table in enumerate(tables):
            if samples is not None and table.bins > samples:
                raise ValueError(f"{i}.bins: {table.bins} quantile bins of {samples} samples would leave bins empty")
            for path in table.by:
                if path not in tolerances and path not in columns:
                    raise ValueError(f"{i}.by: `{path}` is not sampled; by paths are tolerance keys or sampled columns")
        return tables

    @property
    def perturbed_fields(self) -> tuple[str, ...]:
        """Vehicle fields the campaign samples, in tolerance order (polar keys expanded)."""
        return tuple(f for key, dist in self.tolerances.items() for f in dist.fields(key))

    @property
    def sampled_columns(self) -> tuple[str, ...]:
        """Every column of tolerance.campaign.sampling.sample_columns, in its order."""
        return _sampled_columns(self.tolerances)

    @property
    def importance_model(self) -> str:
        """The model `method: importance` samples: the screen's or the truth's (importance.model)."""
        return self.models.truth if self.importance.model == "truth" else self.models.screen

    def column_of(self, path: str) -> str:
        """The sampled column a table path bins: a polar key's radius, else the path itself."""
        dist = self.tolerances.get(path)
        return path if dist is None else dist.binned_column(path)


holds_distributions(CampaignSpec)  # a distribution registered later is a tolerance too


def _sampled_columns(tolerances: dict[str, Any]) -> tuple[str, ...]:
    return (SAMPLE_ID, *(column for key, dist in tolerances.items() for column in dist.columns(key)))
