"""lockin.parquet's one schema (tolerance.campaign.lockin_table, issue 19): every producer's rows
have exactly the schema's columns of their kind, with its dtypes, and a row with a column
dropped, renamed or of another dtype is refused."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tolerance.campaign import lockin_table as lt
from tolerance.campaign.importance_run import importance_row
from tolerance.campaign.tables import probability_tables
from tolerance.campaign.truth import plan, truth_tables
from tolerance.campaign.weighted import Estimate
from tolerance.specs.loading import SpecError
from tests.unit.test_tables import outcomes, spec_with
from tests.unit.test_truth import campaign, screened, truth_of

LIMITS = {"max_load_factor_g": 10.0}
TABLES = [{"by": "asymmetry.cn0", "bins": 4}, {"by": ["asymmetry.cn0", "asymmetry.cm0"], "bins": 3}]


def kinds(frame: pd.DataFrame) -> dict[str, str]:
    """Each column's dtype kind as the schema names them."""
    return {c: lt.INT if pd.api.types.is_integer_dtype(frame[c]) else lt.FLOAT if pd.api.types.is_float_dtype(frame[c])
            else lt.TEXT for c in frame.columns}  # fmt: skip


@pytest.fixture(scope="module")
def screen_rows():
    spec = spec_with(tables=TABLES, limits=LIMITS, samples=3000)
    return spec, probability_tables(outcomes(spec), spec)


def test_the_screen_rows_are_the_schema(screen_rows):
    spec, table = screen_rows
    expected = lt.columns("screen", lt.events(spec.limits), ["asymmetry.cn0", "asymmetry.cm0"])
    assert kinds(table) == expected
    assert set(lt.select(table, lt.OVERALL)["model"]) == {spec.models.screen}
    assert len(lt.select(table, "asymmetry.cn0")) == 4


def test_the_truth_and_strata_rows_are_the_schema():
    samples, spec = screened(), campaign(limits=LIMITS)
    p = plan(samples, spec)
    rows = samples.iloc[p.rows]
    table = truth_tables(p, truth_of(rows, rows["lockin_margin"].to_numpy() > 1.3), spec, "sixdof")
    events = lt.events(spec.limits)
    overall, strata = lt.select(table, lt.OVERALL, "sixdof"), lt.select(table, lt.STRATA, "sixdof")
    assert len(overall) == 1 and len(strata) == p.runs.size
    assert set(overall.dropna(axis=1).columns) == set(lt.columns("truth", events))  # the strata's own columns NaN
    # stacked under the overall row, where it is NaN, the strata's integer screen_n_lockin is stored as float
    assert kinds(strata.dropna(axis=1, how="all")) | {"screen_n_lockin": lt.INT} == lt.columns("strata", events)
    assert set(table.columns) == set(lt.columns("truth", events)) | set(lt.columns("strata", events))


def test_the_importance_row_is_the_schema():
    e = Estimate(n=8192, n_events=17, p=3e-6, variance=1e-12, cv=0.33, ess=900.0, ess_events=12.5, ci_low=1e-6, ci_high=6e-6,
                 confidence=0.95)  # fmt: skip
    row = importance_row("analytical", "importance", e, 0.1)
    assert kinds(row) == lt.columns("importance")
    assert (row["n_lockin"].item(), row["p_lockin"].item(), row["defensive"].item()) == (17, 3e-6, 0.1)


@settings(max_examples=40, deadline=None)
@given(data=st.data(), change=st.sampled_from(["drop", "rename", "recast"]))
def test_a_wrong_row_is_refused(screen_rows, data, change):
    spec, table = screen_rows
    column = data.draw(st.sampled_from(list(table.columns)))
    if change == "drop":
        wrong = table.drop(columns=column)
    elif change == "rename":
        wrong = table.rename(columns={column: column + "s"})
    else:
        values = table[column]
        wrong = table.assign(**{column: values.astype(str) if pd.api.types.is_numeric_dtype(values) else np.arange(len(table))})
    with pytest.raises(ValueError, match=r"lockin\.parquet's screen rows"):
        lt.rows("screen", wrong, lt.events(spec.limits), ["asymmetry.cn0", "asymmetry.cm0"])
    lt.rows("screen", table, lt.events(spec.limits), ["asymmetry.cn0", "asymmetry.cm0"])  # the right one is not


def test_a_count_of_another_dtype_and_an_unknown_kind_are_refused(screen_rows):
    spec, table = screen_rows
    with pytest.raises(ValueError, match="dtypes"):
        lt.rows("screen", table.assign(n=table["n"].astype(float)), lt.events(spec.limits), ["asymmetry.cn0", "asymmetry.cm0"])
    with pytest.raises(ValueError, match="kinds: screen, truth, strata, importance"):
        lt.columns("subset")


def test_a_file_without_a_column_every_row_has_is_refused(screen_rows, tmp_path):
    _, table = screen_rows
    lt.check_file(table, tmp_path / "lockin.parquet")
    for column in lt.REQUIRED:
        with pytest.raises(SpecError, match=rf"lockin\.parquet lacks the columns \['{column}'\]: it was made by another version"):
            lt.check_file(table.drop(columns=column), tmp_path / "lockin.parquet")
