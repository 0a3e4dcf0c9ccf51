"""Figures of a campaign report, one function per figure: data in, matplotlib Figure out.

No I/O and no physics here: the numbers come from the run directory and from library calls
made by tolerance.report.build. Coefficients are in the frame of the c.g. offset (offset
along +Y, tolerance.physics.offset_frame.rotate_to_offset_frame), as in the paper's figures.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
import seaborn as sns
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from tolerance.report.style import (
    CLASS_COLORS,
    Quantity,
    grid_shape,
    label,
    level,
    new_figure,
    note,
    pct,
    percent_axis,
    power_of_ten,
    scatter_by_class,
    themed,
)

LINESTYLES = ("-", "--", ":")
NEUTRAL = "0.72"  # grey of what is not split by class
LEGEND_ROOM = 0.6  # of a history panel's data height, added on top for its legend


@themed
def roll_histories(panels: Mapping[str, Sequence[tuple[str, pd.DataFrame]]], model: str, t_max_q_s: float | None = None) -> Figure:
    """Roll rate p(t) beside p_cr(t) of a few samples per roll class (the paper's Fig. 4).

    panels : roll class -> [(legend label, history with t_s, p_rad_s, p_cr_rad_s (s, rad/s))].
    model : label of the model that flew them.
    Each sample's own p_cr is drawn thin black in its line style; -p_cr where p went negative.
    """
    nrows, ncols = grid_shape(len(panels))
    fig, axes = new_figure(nrows, ncols, height_in=3.0 * nrows + 0.4, sharex=True)
    for ax, (name, items) in zip(axes.flat, panels.items()):
        for k, (text, h) in enumerate(items):
            style = LINESTYLES[k % len(LINESTYLES)]
            ax.plot(h["t_s"], h["p_rad_s"], color=CLASS_COLORS[name], ls=style, lw=1.8, label=text)
            ax.plot(h["t_s"], h["p_cr_rad_s"], color="k", ls=style, lw=0.9, label="$p_{cr}$" if k == 0 else None)
            if (h["p_rad_s"] < 0).any():
                ax.plot(h["t_s"], -h["p_cr_rad_s"], color="0.5", ls=style, lw=0.9, label="$-p_{cr}$" if k == 0 else None)
        if t_max_q_s is not None:
            ax.axvline(t_max_q_s, color="0.4", lw=0.8, ls="-.")
        ax.set_title(label(name))
        low, high = ax.get_ylim()
        ax.set_ylim(low, high + LEGEND_ROOM * (high - low))  # the legend above the curves
        ax.legend(fontsize="small", loc="upper left")
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    for column in axes.T:
        lowest = [ax for ax in column if ax.get_visible()][-1]
        lowest.set_xlabel("time t (s)")
        lowest.xaxis.set_tick_params(labelbottom=True)
    for ax in axes[:, 0]:
        ax.set_ylabel("roll rate p (rad/s)")
    note(fig, f"re-flown with the {model} from the sampled columns; dash-dot line: max q")
    return fig


@themed
def delta_p_vs_asymmetry(cn0: np.ndarray, cm0: np.ndarray, delta_p: np.ndarray, roll_class: np.ndarray,
                         subsample_note: str, names: tuple[Quantity, Quantity], lockin_delta_p: float | None = None,
                         stands_for: dict[str, float] | None = None) -> Figure:  # fmt: skip
    """Roll-rate change by max q against C_n0 and C_m0, coloured by class (Figs. 3 and 6).

    cn0, cm0 : (n,) trim moments in the c.g.-offset frame; delta_p : (n,) rad/s; names : of C_n0,
    C_m0; stands_for : vehicles of each class in all, when the points are a subsample."""
    fig, axes = new_figure(1, 2, height_in=4.4, sharey=True)
    power = power_of_ten(np.concatenate([cn0, cm0]))
    for ax, x, name in zip(axes[0], (cn0, cm0), names):
        scatter_by_class(ax, x * 10.0**-power, delta_p, roll_class, stands_for=stands_for)
        if lockin_delta_p is not None:
            ax.axhline(lockin_delta_p, color="k", lw=0.8, ls="--")
        ax.set_xlabel(name.axis(power))
    axes[0, 0].set_ylabel("roll-rate change by max q, $\\Delta p$ (rad/s)")
    extra = "" if lockin_delta_p is None else f"; dashed: the paper's lock-in $\\Delta p$ = {lockin_delta_p:g} rad/s"
    note(fig, f"moments in the c.g.-offset frame (offset along +Y); {subsample_note}{extra}")
    return fig


@themed
def table_probability(low: np.ndarray, high: np.ndarray, p: np.ndarray, ci_low: np.ndarray, ci_high: np.ndarray,
                      column: Quantity, confidence: float, overall: float | None = None, model: str = "") -> Figure:  # fmt: skip
    """P(lock-in) in each bin [low, high) of one sampled column, with its bounds as a band, at
    the fidelity of `model` (said in the title).

    All arrays (n_bins,), bins contiguous and increasing (quantile bins of the samples)."""
    fig, axes = new_figure(1, 1, height_in=3.6)
    ax = axes[0, 0]
    power = power_of_ten(np.append(low, high))
    edges = np.append(low, high[-1]) * 10.0**-power
    band = f"one-sided {level(confidence)} bounds ({level(2 * confidence - 1)} interval)"
    ax.stairs(ci_high, edges, baseline=ci_low, fill=True, alpha=0.3, color=CLASS_COLORS["persistent_lockin"], label=band)
    ax.stairs(p, edges, baseline=None, color=CLASS_COLORS["persistent_lockin"], lw=2, label="P(persistent lock-in) in the bin")
    if overall is not None:
        ax.axhline(overall, color="0.3", lw=0.8, ls="--", label=f"all samples: {pct(overall)}")
    ax.set_xlabel(column.axis(power))
    ax.set_ylabel("P(persistent lock-in)")
    ax.set_ylim(bottom=0)
    percent_axis(ax.yaxis)
    ax.legend(fontsize="small")
    if model:
        ax.set_title(f"at {model} fidelity")
    return fig


MAX_EDGE_LABELS = 9  # per heat-map axis, so that labels of 8.5 pt never touch
MAX_ANNOTATED_COLUMNS = 10  # cells narrower than this many per panel cannot hold '0.950'


def _edge_ticks(low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, list[str], int]:
    """Tick positions at the bin edges (every k-th when there are many), their labels in a
    shared power of ten, and that power (for the axis label). low, high : (n_bins,) contiguous."""
    edges = np.append(low, high[-1])
    power = power_of_ten(edges)
    at = np.arange(0, edges.size, int(np.ceil(edges.size / MAX_EDGE_LABELS)))
    return at, [f"{e * 10.0**-power:.2f}" for e in edges[at]], power


@themed
def table_heatmap(p: np.ndarray, upper: np.ndarray, x_bins: tuple[np.ndarray, np.ndarray], y_bins: tuple[np.ndarray, np.ndarray],
                  x_column: Quantity, y_column: Quantity, confidence: float, model: str = "") -> Figure:  # fmt: skip
    """P(lock-in) and its upper bound over a two-way table (cells (n_y, n_x); x_bins, y_bins
    the (low, high) edges of each axis's bins), ticks at the bin edges, at the fidelity of
    `model` (said in the titles). Empty cells are blank."""
    fig, axes = new_figure(1, 2, height_in=4.6)
    x_at, x_labels, x_power = _edge_ticks(*x_bins)
    y_at, y_labels, y_power = _edge_ticks(*y_bins)
    vmax = float(np.nanmax(upper)) if np.isfinite(upper).any() else 1.0
    annotate = p.shape[1] <= MAX_ANNOTATED_COLUMNS
    titles = ("P(persistent lock-in)", f"upper one-sided {level(confidence)} bound")
    for ax, values, title in zip(axes[0], (p, upper), titles):
        labels = np.vectorize(lambda x: pct(x).rstrip("%"))(values) if annotate else False
        sns.heatmap(values, ax=ax, annot=labels, fmt="", annot_kws={"fontsize": "small"}, cmap="rocket_r", vmin=0, vmax=vmax,
                    xticklabels=False, yticklabels=False, cbar_kws={"shrink": 0.8})  # fmt: skip
        percent_axis(ax.collections[0].colorbar.ax.yaxis)
        ax.invert_yaxis()
        ax.set_title(title + (f" at {model} fidelity" if model else "") + (", % in the cells" if annotate else ""))
        ax.set_xticks(x_at, x_labels, rotation=45 if len(x_at) > 6 else 0)
        ax.set_yticks(y_at, y_labels)
        ax.set_xlabel(x_column.axis(x_power))
    axes[0, 0].set_ylabel(y_column.axis(y_power))
    return fig


@themed
def trim_response(delta0_deg: np.ndarray, orientation_deg: np.ndarray, value: np.ndarray, value_label: str,
                  subsample_note: str, critical_delta0_deg: float | None = None) -> Figure:  # fmt: skip
    """A response (Δp at max q, or the maximum load factor) against the modified trim
    magnitude δ'0 (Eq. 23) coloured by its orientation φ'0 (Eq. 24, c.g.-offset frame), and
    against φ'0 coloured by δ'0 (the paper's Figs. 7 and 8). All arrays (n,)."""
    fig, axes = new_figure(1, 2, height_in=4.2, sharey=True)
    left = axes[0, 0].scatter(delta0_deg, value, c=orientation_deg, cmap="twilight", vmin=-180, vmax=180, s=5, lw=0,
                              alpha=0.7, rasterized=True)  # fmt: skip
    fig.colorbar(left, ax=axes[0, 0], location="top", shrink=0.8, label="colour: orientation $\\varphi'_0$ (deg)", ticks=[-180, -90, 0, 90, 180])
    right = axes[0, 1].scatter(orientation_deg, value, c=delta0_deg, cmap="viridis", s=5, lw=0, alpha=0.7, rasterized=True)
    fig.colorbar(right, ax=axes[0, 1], location="top", shrink=0.8, label="colour: $\\delta'_0$ (deg)")
    if critical_delta0_deg is not None:
        axes[0, 0].axvline(critical_delta0_deg, color="k", lw=0.8, ls="--",
                           label=f"paper's critical in-plane $\\delta'_0$ = {critical_delta0_deg:g}°")  # fmt: skip
        axes[0, 0].legend(fontsize="small", loc="upper right")
    axes[0, 0].set_xlabel("modified trim angle $\\delta'_0$ (deg, Eq. 23)")
    axes[0, 1].set_xlabel("orientation $\\varphi'_0$ (deg, Eq. 24; ±90°: in plane with the offset)")
    axes[0, 1].set_xticks([-180, -90, 0, 90, 180])
    axes[0, 0].set_ylabel(value_label)
    note(fig, subsample_note)
    return fig


@themed
def outcome_distributions(panels: Sequence[tuple[Quantity, np.ndarray, np.ndarray, Sequence[tuple[float, str]]]], model: str,
                          per_bin: str = "vehicles per bin", samples: str = "all samples, binned") -> Figure:  # fmt: skip
    """Histograms (on a log axis) of outcome columns of samples flown by `model`, each limit
    marked: counts of all samples by default; an importance-sampled run's weighted shares with
    its own `per_bin` (the y label) and `samples` (what the note says they are).

    panels : [(column, counts or shares (n_bins,), edges (n_bins + 1,), [(threshold, legend text)])]."""
    nrows, ncols = grid_shape(len(panels), max_cols=2)
    fig, axes = new_figure(nrows, ncols, height_in=3.6 * nrows)
    for ax, (column, counts, edges, limits) in zip(axes.flat, panels):
        ax.stairs(counts, edges, fill=True, color=NEUTRAL)  # not a class colour: every class is in it
        ax.set_yscale("log")
        for k, (threshold, text) in enumerate(limits):
            ax.axvline(threshold, color="k", lw=1.5, ls=LINESTYLES[k % 3], label=text)
        if limits:
            ax.legend(fontsize="small")
        ax.set_xlabel(column.axis())
        ax.set_ylabel(per_bin)
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    note(fig, f"{samples}; flown by the {model}")
    return fig


@themed
def truth_comparison(screen_dp: np.ndarray, truth_dp: np.ndarray, screen_class: np.ndarray, agree: np.ndarray,
                     confusion: pd.DataFrame, screen: str, truth: str, stands_for: dict[str, float] | None = None) -> Figure:  # fmt: skip
    """Δp at max q of the truth model (`truth`, e.g. the 6-DOF) against the screen (`screen`,
    e.g. the analytical program) on the truth runs (n,) (coloured by the screen's class, crosses
    where the classes differ), and the confusion matrix of classes (rows screen, columns truth):
    the estimated share of all vehicles in each cell (0..1, summing to 1)."""
    fig, axes = new_figure(1, 2, height_in=4.6)
    ax = axes[0, 0]
    scatter_by_class(ax, screen_dp[agree], truth_dp[agree], screen_class[agree], size=14, stands_for=stands_for)
    if (~agree).any():
        ax.scatter(screen_dp[~agree], truth_dp[~agree], marker="x", s=30, color="k", lw=1.0,
                   label=f"classes differ ({(~agree).sum()})")  # fmt: skip
        ax.legend(fontsize="small", markerscale=1.2)
    both = np.concatenate([screen_dp, truth_dp])
    span = [float(np.nanmin(both)), float(np.nanmax(both))]
    ax.plot(span, span, color="0.4", lw=0.8, ls="--")
    ax.set_xlabel(f"{screen} $\\Delta p$ at max q (rad/s)")
    ax.set_ylabel(f"{truth} $\\Delta p$ at max q (rad/s)")
    shares = confusion.to_numpy()
    smallest = shares[shares > 0].min(initial=1.0)
    # shades on a log scale: the off-diagonal cells, a few tenths of a percent, beside 90 % on the diagonal
    sns.heatmap(np.where(shares > 0, shares, np.nan), ax=axes[0, 1], annot=np.vectorize(pct)(shares), fmt="",
                annot_kws={"fontsize": "small"}, cmap="Blues", norm=LogNorm(min(smallest, 0.1), 1.0), cbar=False,
                xticklabels=[label(c) for c in confusion.columns], yticklabels=[label(r) for r in confusion.index])  # fmt: skip
    axes[0, 1].set_title("share of all vehicles (blank: none)")
    axes[0, 1].grid(False)
    axes[0, 1].set_xlabel(f"{truth} class")
    axes[0, 1].set_ylabel(f"{screen} class")
    axes[0, 1].tick_params(axis="x", labelrotation=40)
    for tick in axes[0, 1].get_xticklabels():
        tick.set(ha="right", rotation_mode="anchor")
    axes[0, 1].tick_params(axis="y", labelrotation=0)
    note(fig, f"{screen_dp.size:,} truth runs ({truth}); dashed: equal Δp")
    return fig


ROW_IN = 0.3  # height of one stratum's row in strata_runs


@themed
def strata_runs(rows: Sequence[str], low: np.ndarray, high: np.ndarray, run_row: np.ndarray, margin: np.ndarray,
                truth_class: np.ndarray, counts: np.ndarray, classes: Sequence[str], screen_class: Sequence[str],
                screen: str, truth: str) -> Figure:  # fmt: skip
    """The truth runs by stratum, one row per stratum (and screen class within it). Left: each
    run's screen lock-in margin, coloured by the truth's class (jittered up and down in its row),
    over its stratum's margin range (a grey bar: the strata edges). Right: the row's confusion
    matrix, the truth's classes of its runs (counts, shaded by their share of the row; outlined:
    the screen's class, where the models agree).

    rows : (R,) labels; low, high : (R,) margin range of each row's stratum; run_row : (m,) int,
    row of each run; margin : (m,) the screen's lock-in margin; truth_class : (m,) str;
    counts : (R, len(classes)) runs of each truth class; screen_class : (R,) the screen's class.
    """
    n_rows = len(rows)
    fig, axes = new_figure(1, 2, height_in=1.9 + ROW_IN * n_rows, gridspec_kw={"width_ratios": [2.2, 1]})
    ax, right = axes[0]
    centre = np.arange(n_rows) + 0.5  # rows as the heat map's cells: [r, r + 1)
    ax.barh(centre, high - low, left=low, height=0.8, color="0.92", edgecolor="0.45", lw=0.8)
    jitter = np.random.default_rng(0).uniform(-0.3, 0.3, run_row.size)  # seeded: the same picture every time
    scatter_by_class(ax, margin, centre[run_row] + jitter, truth_class, size=12)
    ax.axvline(1.0, color="k", lw=0.8, ls="--")
    ax.legend(title=f"{truth} class of the run", loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=3, fontsize="small",
              title_fontsize="small", markerscale=2.0, frameon=False)  # fmt: skip
    ax.set_yticks(centre, rows)
    ax.set_ylim(n_rows, 0)
    ax.set_ylabel("stratum")
    ax.set_xlabel(f"{screen} lock-in margin (–; dashed: 1, held)")
    share = counts / np.maximum(counts.sum(1, keepdims=True), 1)
    sns.heatmap(share, ax=right, annot=counts, fmt="d", annot_kws={"fontsize": "small"}, cmap="Blues", vmin=0, vmax=1, cbar=False,
                xticklabels=[label(c) for c in classes], yticklabels=False)  # fmt: skip
    right.grid(False)
    for r, name in enumerate(screen_class):
        if name in classes:
            right.add_patch(Rectangle((list(classes).index(name), r), 1, 1, fill=False, ec="k", lw=1.6))
    right.set_title(f"{truth} runs in the row, by class")
    right.set_xlabel(f"{truth} class")
    right.tick_params(axis="x", labelrotation=40)
    for tick in right.get_xticklabels():
        tick.set(ha="right", rotation_mode="anchor")
    right.set_ylim(n_rows, 0)
    note(fig, f"{run_row.size:,} truth runs; outlined: the screen's class; lock-in margin: min |p|/p_cr through max q over the lock floor")
    return fig
