"""lockin.parquet, the probability tables of a run: its rows, their columns and dtypes, in one
place. Every producer (the screen's tables, tolerance.campaign.tables; the truth's overall
and strata rows, tolerance.campaign.truth; importance sampling's row,
tolerance.campaign.importance_run) makes its rows with `rows`, which refuses a column the
schema does not have, lacks one it needs, or has another dtype; the readers (the designs'
estimates, the integrity checks, the report) select rows with `select` and check a file with
`check_file`.

A row is of one `kind`, and has its KEYS, its COUNTS, the four columns of each of its events
(event_columns: a count, a fraction, a lower and an upper bound) and the columns of its kind:

- "screen": a cell of the overall table or of a `tables` entry, at the screen's fidelity
  (Clopper-Pearson bounds); the bin edges `<column>_low`, `<column>_high` of the columns it is
  binned by (NaN in the tables not binned by one);
- "truth": the overall row at the truth's fidelity (the multi-fidelity estimate);
- "strata": a stratum of the truth runs (STRATUM: its screen class, its lock-in margin's edges,
  its weight, the screen's lock-ins in it) with the truth's counts in its runs;
- "importance": the weighted estimate of importance sampling (its lock-in only; WEIGHTED).

Stacked (a file holds the screen's rows and the truth's), a column that only some kinds have is
NaN in the others' rows (an integer column then stored as float).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path

import pandas as pd

from tolerance.physics.classify import CLASSES
from tolerance.specs.loading import SpecError

OVERALL, STRATA = "overall", "strata"  # `table` of the overall rows and of the per-stratum rows
TEXT, INT, FLOAT = "text", "int", "float"
KEYS = {"table": TEXT, "bin": INT, "model": TEXT, "method": TEXT}  # table: OVERALL, STRATA or a table's name
COUNTS = {"n": INT, "truth_runs": INT}  # samples (of the cell, the stratum, or every one); truth runs among them
STRATUM = {"screen_class": TEXT, "lockin_margin_low": FLOAT, "lockin_margin_high": FLOAT, "weight": FLOAT, "screen_n_lockin": INT}
WEIGHTED = {"cv": FLOAT, "variance": FLOAT, "ess_events": FLOAT, "defensive": FLOAT}
LOCKIN = "lockin"  # the event of every row
FIGURES = ("n", "n_lockin", "p_lockin", "ci_low", "ci_high")  # what an estimate is read from
REQUIRED = (*KEYS, *COUNTS, *FIGURES[1:])  # in every row of every file
KINDS = ("screen", "truth", "strata", "importance")


def event_columns(event: str) -> dict[str, str]:
    """The columns of an event ("lockin", a limit's name, class_<name>): n_<event>, p_<event>,
    and its bounds ci_low, ci_high (lockin) or ci_low_<event>, ci_high_<event>."""
    suffix = "" if event == LOCKIN else f"_{event}"
    return {"n": f"n_{event}", "p": f"p_{event}", "low": f"ci_low{suffix}", "high": f"ci_high{suffix}"}


def events(limits: Iterable[str]) -> list[str]:
    """The events of a campaign's rows: lock-in, each limit, each roll class."""
    return [LOCKIN, *limits, *(f"class_{name}" for name in CLASSES)]


def edge_columns(column: str) -> tuple[str, str]:
    """The bounds of a bin of `column`, [low, high)."""
    return f"{column}_low", f"{column}_high"


def columns(kind: str, events: Iterable[str] = (LOCKIN,), binned: Iterable[str] = ()) -> dict[str, str]:
    """Column -> dtype kind (TEXT, INT, FLOAT) of the rows of `kind` with these events and
    (screen rows) bin edges of the columns `binned`."""
    if kind not in KINDS:
        raise ValueError(f"lockin.parquet has no rows of kind {kind!r}; its kinds: {', '.join(KINDS)}")
    out = dict(KEYS)
    if kind == "screen":
        out |= {edge: FLOAT for column in binned for edge in edge_columns(column)}
    out |= COUNTS | (STRATUM if kind == "strata" else {})
    for event in (LOCKIN,) if kind == "importance" else events:
        names = event_columns(event)
        out |= {names["n"]: INT, names["p"]: FLOAT, names["low"]: FLOAT, names["high"]: FLOAT}
    return out | (WEIGHTED if kind == "importance" else {})


def _dtype_kind(series: pd.Series) -> str | None:
    dtype = series.dtype
    if pd.api.types.is_bool_dtype(dtype):
        return None
    if pd.api.types.is_integer_dtype(dtype):
        return INT
    if pd.api.types.is_float_dtype(dtype):
        return FLOAT
    if pd.api.types.is_object_dtype(dtype) or pd.api.types.is_string_dtype(dtype):
        return TEXT if series.map(lambda v: isinstance(v, str)).all() else None
    return None


def rows(kind: str, data: Mapping | pd.DataFrame, events: Iterable[str] = (LOCKIN,), binned: Iterable[str] = ()) -> pd.DataFrame:
    """The rows of `kind` made of `data` (a frame, or its columns: arrays, with scalars
    broadcast), in its column order: ValueError when a column is not the schema's (`columns`),
    one is missing, or one has another dtype (a producer's mistake)."""
    frame = data if isinstance(data, pd.DataFrame) else pd.DataFrame(data)
    expected = columns(kind, events, binned)
    unknown, missing = [c for c in frame.columns if c not in expected], [c for c in expected if c not in frame.columns]
    if unknown or missing:
        raise ValueError(f"lockin.parquet's {kind} rows: columns {unknown} are not the schema's, {missing} are missing")
    wrong = {c: str(frame[c].dtype) for c, want in expected.items() if _dtype_kind(frame[c]) != want}
    if wrong:
        raise ValueError(f"lockin.parquet's {kind} rows: columns {wrong} are not of the schema's dtypes "
                         f"({ {c: expected[c] for c in wrong} })")  # fmt: skip
    return frame


def stack(parts: list[pd.DataFrame]) -> pd.DataFrame:
    """The rows of a file, one kind after another (their own columns NaN in the others' rows)."""
    return parts[0] if len(parts) == 1 else pd.concat(parts, ignore_index=True)


def select(tables: pd.DataFrame, table: str, model: str | None = None) -> pd.DataFrame:
    """The rows of `table` (OVERALL, STRATA or a table's name), of `model` when given."""
    chosen = tables["table"] == table
    return tables[chosen if model is None else chosen & (tables["model"] == model)]


def check_file(tables: pd.DataFrame, path: Path, needed: Iterable[str] = REQUIRED, what: str = "") -> None:
    """SpecError naming the file when it lacks a column every row has (or those `needed`, of
    `what`): it was not written by this version of tolerance."""
    missing = [c for c in needed if c not in tables.columns]
    if missing:
        raise SpecError(f"{path} lacks the {what}columns {missing}: it was made by another version of tolerance")
