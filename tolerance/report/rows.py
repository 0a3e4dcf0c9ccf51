"""The rows every run's report shares, plain or weighted: a limit's name, a value with its unit,
each tolerance in words."""

from __future__ import annotations

from typing import TYPE_CHECKING

from tolerance.report.style import DIMENSIONLESS, quantity

if TYPE_CHECKING:
    from tolerance.report.run_data import RunData

LOAD_FACTOR = "max_load_factor_g"


def amount(column: str, value: float) -> str:
    """A value of a column with its unit: '10 g'; '1.2' for a ratio."""
    unit = quantity(column).unit
    return f"{value:g}" + ("" if unit == DIMENSIONLESS else f" {unit}")


def limit_name(column: str, threshold: float) -> str:
    """'max lateral load factor > 10 g'."""
    return f"{quantity(column).words} > {amount(column, threshold)}"


def _distribution(spec: dict) -> str:
    """'normal (mean 0, std 0.00015)', 'polar (radius rayleigh (scale 0.0015))' from a dump."""
    params = ", ".join(f"{k} {_distribution(v) if isinstance(v, dict) else f'{v:g}'}" for k, v in spec.items() if k != "dist")
    return f"{spec['dist']} ({params})"


def tolerance_rows(run: RunData) -> list[dict]:
    """Each tolerance: its key, the sampled quantity in words with its unit, its distribution."""
    rows = []
    for key, dist in run.campaign.tolerances.items():
        q = quantity(run.campaign.column_of(key), run.vehicle)
        rows.append({"key": key, "name": q.html, "unit": q.unit, "dist": _distribution(dist.model_dump(exclude_defaults=True))})
    return rows
