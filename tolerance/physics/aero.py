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
    i, w = row_interval(nodes, x)
    return on_interval(values, i, w)


@njit(cache=True, error_model="numpy")
def row_interval(nodes, x):
    """(i, w) of x for on_interval: its interval i and fraction w, or i = -1 before the first
    node (or with one node) and i = n_nodes - 1 from the last on (the end values). One search
    serves every table on these nodes."""
    n = nodes.size
    if n == 1 or x <= nodes[0]:
        return -1, 0.0
    if x >= nodes[n - 1]:
        return n - 1, 0.0
    i = 0
    while x >= nodes[i + 1]:
        i += 1
    return i, (x - nodes[i]) / (nodes[i + 1] - nodes[i])


@njit(cache=True, error_model="numpy")
def on_interval(values, i, w):
    """A table row's value at row_interval's (i, w): linear inside, the end values beyond."""
    if i < 0:
        return values[0]
    if i == values.size - 1:
        return values[i]
    return values[i] * (1.0 - w) + values[i + 1] * w


@dataclass(frozen=True)
class MachGrid:
    """Mach nodes with a uniform grid of cells, each holding the interval its lower edge lies
    in and that interval's nodes, so that the interval of a Mach number is one lookup and two
    comparisons (`mach_interval`): code a compiled loop over vehicles vectorises. Tables on
    these nodes are taken as the value at each interval's left node and the slope over it
    (`intervals`): table_lookup's rule (linear, constant beyond the ends) up to rounding.

    nodes : (n_nodes,) strictly increasing, at least two (a one-row table gets a second node,
    with slope zero); cells : (n_cells, 4) interval, the node before it (-inf for the first),
    its left node, its right node (inf for the last); per_cell : cells per unit Mach."""

    nodes: np.ndarray
    cells: np.ndarray
    per_cell: float

    @classmethod
    def of(cls, nodes: np.ndarray) -> MachGrid:
        nodes = np.asarray(nodes, dtype=float)
        if nodes.size == 1:
            nodes = np.array([nodes[0], nodes[0] + 1.0])
        span = nodes[-1] - nodes[0]
        # four cells to the closest pair of nodes: a cell holds at most one node, and one cell
        # either way (rounding of the cell number) is one interval either way
        n_cells = int(np.ceil(4.0 * span / np.diff(nodes).min()))
        if n_cells > MAX_CELLS:
            raise ValueError(f"Mach nodes {nodes.tolist()} are too close together for the lookup grid")
        edges = nodes[0] + np.arange(n_cells) * (span / n_cells)
        interval = np.clip(np.searchsorted(nodes, edges, side="right") - 1, 0, nodes.size - 2)
        before = np.concatenate([[-np.inf], nodes[:-2]])
        right = np.append(nodes[1:-1], np.inf)  # x at the last node stays in the last interval
        return cls(nodes, np.stack([interval, before[interval], nodes[interval], right[interval]], axis=1), n_cells / span)

    def intervals(self, values: np.ndarray) -> np.ndarray:
        """Tables (..., n_rows) on these nodes (or one row) as (..., n_nodes - 1, 2): the value
        at each interval's left node and the slope over the interval."""
        values = np.asarray(values, dtype=float)
        if values.shape[-1] == 1:
            return np.stack([values, np.zeros_like(values)], axis=-1)
        return np.stack([values[..., :-1], np.diff(values, axis=-1) / np.diff(self.nodes)], axis=-1)


MAX_CELLS = 1 << 20


@njit(cache=True, error_model="numpy", forceinline=True, no_cpython_wrapper=True)
def mach_interval(x, nodes, cells, per_cell):
    """(i, x - nodes[i]) for Mach x clipped to the nodes, i the interval with nodes[i] <= x <
    nodes[i + 1] (the last one up to and with its end): a table's value is then value[i] +
    slope[i] (x - nodes[i]) (MachGrid.intervals)."""
    x = min(max(x, nodes[0]), nodes[nodes.size - 1])
    c = min(int((x - nodes[0]) * per_cell), cells.shape[0] - 1)
    up, down = x >= cells[c, 3], x < cells[c, 2]  # a node inside the cell, or a cell rounded up
    left = cells[c, 3] if up else (cells[c, 1] if down else cells[c, 2])
    return int(cells[c, 0]) + up - down, x - left


TABLES = ("ca", "cna", "cma", "cmq", "clp", "cl0")  # AeroTables' coefficients, in the kernels' order


@dataclass(frozen=True)
class AeroTables:
    """Coefficient tables for n vehicles (or trajectory groups) on shared Mach nodes.

    mach : (n_nodes,); ca, cna, cma, cmq, clp, cl0 : (n, n_nodes), per rad where slopes; cl0
    (the roll torque) zeros when not given."""

    mach: np.ndarray
    ca: np.ndarray
    cna: np.ndarray
    cma: np.ndarray
    cmq: np.ndarray
    clp: np.ndarray
    cl0: np.ndarray | None = None

    def __post_init__(self):
        if self.cl0 is None:
            object.__setattr__(self, "cl0", np.zeros_like(self.ca, dtype=float))

    def take(self, index: np.ndarray) -> AeroTables:
        return AeroTables(self.mach, *(getattr(self, k)[index] for k in TABLES))

    def at(self, name: str, mach: np.ndarray) -> np.ndarray:
        return table_lookup(self.mach, getattr(self, name), mach)
