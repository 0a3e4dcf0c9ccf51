"""Probability tables: how often each bad outcome happens, overall and binned by the sampled
tolerances, with exact (Clopper-Pearson) confidence bounds.

Confidence bounds here are one-sided, each at the stated confidence C: P(p <= high) >= C and
P(p >= low) >= C, so [low, high] is a two-sided interval at 2C - 1. That is what a gate of
"no more than P of failures at confidence C" needs (docs/physics.md, Tolerance practice): with
zero failures in N = required_samples(P, C) runs, `high` is P.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from tolerance.campaign import lockin_table as lt
from tolerance.physics.classify import CLASSES, PERSISTENT_LOCKIN
from tolerance.specs.campaign import CampaignSpec, TableSpec

__all__ = ["clopper_pearson", "probability_tables", "quantile_bins", "required_samples"]


def clopper_pearson(k, n, confidence: float, *, two_sided: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Exact binomial confidence bounds on p from k events in n trials.

    Parameters
    ----------
    k, n : int or array_like of int, broadcastable, 0 <= k <= n (n = 0 gives [0, 1]).
    confidence : C in (0, 1).
    two_sided : False (default): `low` and `high` are each one-sided bounds at C. True: the
        equal-tailed two-sided interval at C (each tail (1 - C)/2).

    Returns
    -------
    low, high : ndarray of the broadcast shape (float for scalar inputs). low = 0 when k = 0
        and high = 1 when k = n; the other bound is then in closed form, (1 - C)^(1/n) for
        low at k = n and 1 - (1 - C)^(1/n) for high at k = 0 (one-sided).
    """
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    k, n = np.broadcast_arrays(np.asarray(k), np.asarray(n))
    if np.any(k < 0) or np.any(k > n):
        raise ValueError("clopper_pearson needs 0 <= k <= n")
    tail = (1 - confidence) / 2 if two_sided else 1 - confidence
    k, n = k.astype(float), n.astype(float)
    inner = (k > 0) & (k < n)
    ks, ns = np.where(inner, k, 1.0), np.where(inner, n, 2.0)  # valid beta parameters everywhere
    n_safe = np.maximum(n, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        low = np.where(k == 0, 0.0, np.where(k == n, np.exp(np.log(tail) / n_safe), stats.beta.ppf(tail, ks, ns - ks + 1)))
        high = np.where(k == n, 1.0, np.where(k == 0, -np.expm1(np.log(tail) / n_safe), stats.beta.isf(tail, ks + 1, ns - ks)))
    if low.ndim == 0:
        return float(low), float(high)
    return low, high


def required_samples(p, confidence):
    """Runs needed to show P(failure) <= p at `confidence` with zero failures (Tolerance practice).

    N = ceil(ln(1 - C) / ln(1 - p)); e.g. p = 0.27 %, C = 95 % gives 1,109.

    Parameters
    ----------
    p, confidence : float or array_like, each in (0, 1), broadcastable.

    Returns
    -------
    n : int, or ndarray of int64 for array inputs.
    """
    p, confidence = np.asarray(p, dtype=float), np.asarray(confidence, dtype=float)
    if np.any((p <= 0) | (p >= 1)) or np.any((confidence <= 0) | (confidence >= 1)):
        raise ValueError("required_samples needs p and confidence in (0, 1)")
    ratio = np.log1p(-confidence) / np.log1p(-p)
    # A ratio that is an integer up to rounding needs that integer, not the next one.
    n = np.maximum(np.ceil(ratio * (1 - 1e-12)), 1).astype(np.int64)
    return int(n) if n.ndim == 0 else n


def quantile_bins(x: np.ndarray, bins: int, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bins of about len(x)/bins samples each: (code per sample, low edges, high edges).
    Bin i is [low_i, high_i), the last one closed; tied quantiles merge bins."""
    if np.isnan(x).any():
        raise ValueError(f"`{name}` has NaN values; it cannot be binned")
    edges = np.unique(np.quantile(x, np.linspace(0.0, 1.0, bins + 1)))
    if edges.size == 1:
        edges = np.repeat(edges, 2)
    return np.searchsorted(edges[1:-1], x, side="right"), edges[:-1], edges[1:]


def _cells(samples: pd.DataFrame, spec: CampaignSpec, table: TableSpec) -> tuple[np.ndarray, int, dict[str, np.ndarray]]:
    """(cell code per sample, number of cells, bin-edge columns of the cells) of one table."""
    code, n_cells, edges = np.zeros(len(samples), dtype=np.int64), 1, {}
    for path in table.by:
        column = spec.column_of(path)
        if column not in samples:
            raise ValueError(f"samples have no column `{column}` (table `{table.name}`)")
        c, low, high = quantile_bins(samples[column].to_numpy(dtype=float), table.bins, column)
        code = code * low.size + c
        edges = {k: np.repeat(v, low.size) for k, v in edges.items()}
        edges |= dict(zip(lt.edge_columns(column), (np.tile(low, n_cells), np.tile(high, n_cells))))
        n_cells *= low.size
    return code, n_cells, edges


def outcome_events(samples: pd.DataFrame, spec: CampaignSpec) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(class code per sample, limit name -> event mask) of an outcome table."""
    if "roll_class" not in samples:
        raise ValueError("samples have no column `roll_class`")
    observed = pd.Categorical(samples["roll_class"])
    to_class = np.append(pd.Index(CLASSES).get_indexer(observed.categories), -1)  # code -1 (missing) -> -1
    codes = to_class[observed.codes].astype(np.int64)
    if np.any(codes < 0):
        unknown = sorted({str(v) for v in np.asarray(observed)[codes < 0]})
        raise ValueError(f"`roll_class` has values that are not classes: {unknown} (classes: {', '.join(CLASSES)})")
    limits = {}
    for name, threshold in spec.limits.items():
        if name not in samples:
            raise ValueError(f"samples have no column `{name}` (limit `limits.{name}`)")
        limits[name] = samples[name].to_numpy(dtype=float) > threshold  # NaN is no event
    return codes, limits


def event_counts(cell: np.ndarray, n_cells: int, classes: np.ndarray, limits: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per event (lockin_table.events: lockin, each limit, class_<name> for each class): its
    count per cell (n_cells,)."""
    by_class = np.bincount(cell * len(CLASSES) + classes, minlength=n_cells * len(CLASSES)).reshape(n_cells, -1)
    out = {lt.LOCKIN: by_class[:, PERSISTENT_LOCKIN]}
    out |= {limit: np.bincount(cell[event], minlength=n_cells) for limit, event in limits.items()}
    return out | {f"class_{cls}": by_class[:, i] for i, cls in enumerate(CLASSES)}


def count_columns(event: str, k: np.ndarray, n: np.ndarray, confidence: float) -> dict[str, np.ndarray]:
    """The event's columns (lockin_table.event_columns): k, k/n and the one-sided
    Clopper-Pearson bounds."""
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.where(n > 0, k / n, np.nan)
    low, high = clopper_pearson(k, n, confidence)
    names = lt.event_columns(event)
    return {names["n"]: k, names["p"]: p, names["low"]: low, names["high"]: high}


def probability_tables(samples: pd.DataFrame, spec: CampaignSpec) -> pd.DataFrame:
    """The overall table and one per `spec.tables` entry, stacked, of the screen's outcomes.

    Parameters
    ----------
    samples : DataFrame, one row per vehicle: the sampled columns a table bins and the
        outcome columns ``roll_class`` (values of tolerance.physics.classify.CLASSES) and
        one per `spec.limits` key.
    spec : the campaign (tables, limits, gate.confidence).

    Returns
    -------
    DataFrame, one row per table cell (long over tables, wide over outcomes):

    - ``table``: "overall", or the by-paths joined by " x " ("asymmetry.cn0 x asymmetry.cm0");
      ``bin``: the cell's index in its table (row-major over the by-paths); ``model``: the
      screen (`spec.models.screen`, the fidelity of the row's probabilities); ``method``
      "clopper-pearson"; ``truth_runs`` 0 (tolerance.campaign.truth.truth_tables adds the rows
      at the truth's fidelity).
    - ``<column>_low``, ``<column>_high`` for each binned column (a polar key bins
      ``<key>.radius``): the cell's bounds, [low, high) (the top bin closed); NaN in tables
      not binned by that column. Bins are sample quantiles, about n/bins samples each.
    - ``n`` (int64): samples in the cell.
    - ``n_lockin``, ``p_lockin``, ``ci_low``, ``ci_high``: persistent lock-in count, fraction
      and one-sided Clopper-Pearson bounds at ``spec.gate.confidence``.
    - ``n_<limit>``, ``p_<limit>``, ``ci_low_<limit>``, ``ci_high_<limit>`` for each limit
      (event: column > threshold), and the same with ``class_<name>`` for each roll class.

    An empty cell (possible in two-path tables) has n = 0, p NaN and bounds [0, 1].
    """
    confidence = spec.gate.confidence
    classes, limits = outcome_events(samples, spec)
    frames = []
    tables = [(lt.OVERALL, np.zeros(len(samples), dtype=np.int64), 1, {})]
    tables += [(t.name, *_cells(samples, spec, t)) for t in spec.tables]
    for name, cell, n_cells, edges in tables:
        n = np.bincount(cell, minlength=n_cells)
        columns = {"table": np.full(n_cells, name, dtype=object), "bin": np.arange(n_cells), "model": spec.models.screen,
                   "method": "clopper-pearson", **edges, "n": n, "truth_runs": 0}  # fmt: skip
        for event, k in event_counts(cell, n_cells, classes, limits).items():
            columns |= count_columns(event, k, n, confidence)
        frames.append(pd.DataFrame(columns))
    out = pd.concat(frames, ignore_index=True)
    edge_columns = list(dict.fromkeys(c for f in frames[1:] for c in f.columns if c not in frames[0].columns))
    order = [*lt.KEYS, *edge_columns]
    binned = list(dict.fromkeys(spec.column_of(path) for t in spec.tables for path in t.by))
    return lt.rows("screen", out[order + [c for c in frames[0].columns if c not in order]], lt.events(limits), binned)
