"""Aerodynamic coefficient tables against Mach number."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


def table_lookup(nodes: np.ndarray, values: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Linear interpolation in Mach, constant beyond the ends, one table per row.

    nodes : shape (n_nodes,), strictly increasing Mach numbers
    values : shape (n, n_nodes), the coefficient of each of n tables
    x : shape (n,) or (n, m), Mach numbers for each table's row
    """
    x = np.asarray(x, dtype=float)
    rows = np.arange(values.shape[0]).reshape((-1,) + (1,) * (x.ndim - 1))
    if len(nodes) == 1:
        return np.broadcast_to(values[rows, 0], x.shape).copy()
    i = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, len(nodes) - 2)
    w = np.clip((x - nodes[i]) / (nodes[i + 1] - nodes[i]), 0.0, 1.0)
    return values[rows, i] * (1.0 - w) + values[rows, i + 1] * w


@njit(cache=True, error_model="numpy")
def lookup_row(nodes, values, x):
    """Linear in x, constant beyond the ends: aero.table_lookup's rule for one table row."""
    n = nodes.size
    if n == 1 or x <= nodes[0]:
        return values[0]
    if x >= nodes[n - 1]:
        return values[n - 1]
    i = 0
    while x >= nodes[i + 1]:
        i += 1
    w = (x - nodes[i]) / (nodes[i + 1] - nodes[i])
    return values[i] * (1.0 - w) + values[i + 1] * w


@dataclass(frozen=True)
class AeroTables:
    """Coefficient tables for n vehicles (or trajectory groups) on shared Mach nodes.

    mach : (n_nodes,); ca, cna, cma, cmq, clp : (n, n_nodes), per rad where slopes."""

    mach: np.ndarray
    ca: np.ndarray
    cna: np.ndarray
    cma: np.ndarray
    cmq: np.ndarray
    clp: np.ndarray

    def take(self, index: np.ndarray) -> AeroTables:
        return AeroTables(self.mach, *(getattr(self, k)[index] for k in ("ca", "cna", "cma", "cmq", "clp")))

    def at(self, name: str, mach: np.ndarray) -> np.ndarray:
        return table_lookup(self.mach, getattr(self, name), mach)
