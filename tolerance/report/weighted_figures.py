"""Figures of the report of an importance-sampled run (tolerance.report.weighted), one function
per figure: data in, matplotlib Figure out, no I/O. Every sample of the final stage carries its
likelihood ratio w = phi/q (nominal density over the proposal's), so a histogram of the samples
with those weights estimates the distribution over the campaign's own tolerances, not over the
proposal that drew them; each figure says which it shows and which model flew the samples.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from tolerance.report.figures import NEUTRAL
from tolerance.report.style import CLASS_COLORS, Quantity, grid_shape, new_figure, note, themed

LOCKIN_COLOR = CLASS_COLORS["persistent_lockin"]
PROPOSAL_COLOR = "0.25"


@themed
def levels(level: np.ndarray, gamma: np.ndarray, runs: np.ndarray, events: np.ndarray, elite: np.ndarray, model: str) -> Figure:
    """The cross-entropy levels (each (n_levels,)): the score level gamma each reached (1 is the
    event itself) and, per level, the runs, the lock-ins among them and the elite the next
    proposal was fitted to."""
    fig, axes = new_figure(1, 2, height_in=3.6)
    ax = axes[0, 0]
    ax.plot(level, gamma, "o-", color=PROPOSAL_COLOR, label="level γ reached")
    ax.axhline(1.0, color=LOCKIN_COLOR, lw=1.5, ls="--", label="lock-in (score 1)")
    ax.set_xlabel("cross-entropy level")
    ax.set_ylabel("score level γ (lock-in margin)")
    ax.set_xticks(level)
    ax.legend(fontsize="small")
    ax = axes[0, 1]
    width = 0.28
    for k, (counts, name, color) in enumerate(((runs, "runs", NEUTRAL), (elite, "elite (fitted)", PROPOSAL_COLOR),
                                               (events, "lock-ins", LOCKIN_COLOR))):  # fmt: skip
        ax.bar(level + (k - 1) * width, counts, width, color=color, label=name)
    ax.set_yscale("log")
    ax.set_xticks(level)
    ax.set_xlabel("cross-entropy level")
    ax.set_ylabel("samples (unweighted)")
    ax.legend(fontsize="small")
    note(fig, f"adaptive levels of the proposal; flown by the {model}")
    return fig


@themed
def weighted_fields(panels: Sequence[tuple[Quantity, np.ndarray, np.ndarray, np.ndarray, np.ndarray]], model: str) -> Figure:
    """Per perturbed field: the final stage's samples as drawn (the proposal, unweighted), the
    same weighted by φ/q (the campaign's own distribution) and its lock-ins weighted (where
    lock-in comes from), each a density over the bins.

    panels : [(field, edges (n_bins + 1,), drawn, weighted, lock-ins weighted (n_bins,) densities)]."""
    nrows, ncols = grid_shape(len(panels), max_cols=3)
    fig, axes = new_figure(nrows, ncols, height_in=3.0 * nrows)
    for ax, (field, edges, drawn, weighted, lockins) in zip(axes.flat, panels):
        ax.stairs(weighted, edges, fill=True, color=NEUTRAL, label="all, weighted (the tolerances)")
        ax.stairs(drawn, edges, color=PROPOSAL_COLOR, lw=1.2, ls="--", label="as drawn (the proposal)")
        ax.stairs(lockins, edges, color=LOCKIN_COLOR, lw=1.8, label="lock-ins, weighted")
        ax.set_xlabel(field.axis())
        ax.set_ylabel("density")
        ax.set_yticks([])
    axes.flat[0].legend(fontsize="small")
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    note(fig, f"final-stage samples; weighted histograms by φ/q; flown by the {model}")
    return fig
