"""Shared look of every report figure: the seaborn theme, class colours, new figures.

Figures are matplotlib.figure.Figure objects made without pyplot: they render with Agg
(tolerance.report.publish) whatever backend the session has, and none stays registered in
pyplot's global figure list.
"""

from __future__ import annotations

import functools
import math

import matplotlib as mpl
import numpy as np
import seaborn as sns
from matplotlib.figure import Figure

from tolerance.physics.classify import CLASSES

THEME = {**sns.axes_style("whitegrid"), **sns.plotting_context("notebook", font_scale=0.85)}
WIDTH_IN = 10.0  # 1,000 px at the report's 100 dpi: full width of the page's column
_COLORBLIND = sns.color_palette("colorblind", 10)
CLASS_COLORS = dict(zip(CLASSES, [_COLORBLIND[i] for i in (3, 4, 1, 0, 2, 7)]))
NOTE = {"fontsize": "small", "color": "0.35"}


def themed(make):
    """Run a figure function inside the theme (rcParams are read as artists are created)."""

    @functools.wraps(make)
    def wrapper(*args, **kwargs) -> Figure:
        with mpl.rc_context(THEME):
            return make(*args, **kwargs)

    return wrapper


def new_figure(nrows: int = 1, ncols: int = 1, height_in: float = 4.0, **subplots) -> tuple[Figure, np.ndarray]:
    """A constrained-layout figure of the page's width and its axes, shape (nrows, ncols)."""
    fig = Figure(figsize=(WIDTH_IN, height_in), layout="constrained")
    return fig, fig.subplots(nrows, ncols, squeeze=False, **subplots)


def label(name: str) -> str:
    """A roll class or column name for people: 'persistent_lockin' -> 'persistent lockin'."""
    return name.replace("_", " ")


def note(fig: Figure, text: str) -> None:
    """A small grey line above the panels (subsampling, frames, what is marked)."""
    if text:
        fig.suptitle(text, x=0.99, ha="right", **NOTE)


def scatter_by_class(ax, x, y, classes, size: float = 5.0) -> None:
    """One scatter layer per roll class present, in CLASSES order, counts in the legend."""
    classes = np.asarray(classes).astype(str)
    for name in CLASSES:
        mask = classes == name
        if mask.any():
            ax.scatter(x[mask], y[mask], s=size, lw=0, alpha=0.6, color=CLASS_COLORS[name],
                       label=f"{label(name)} ({mask.sum():,})", rasterized=True)  # fmt: skip
    ax.legend(markerscale=2.5, fontsize="small", loc="best")


def sci_axis(ax, which: str = "x") -> None:
    """Coefficients of order 1e-4 with a shared 10^n on the axis rather than long tick labels."""
    ax.ticklabel_format(axis=which, style="sci", scilimits=(-2, 3), useMathText=True)


def grid_shape(n: int, max_cols: int = 3) -> tuple[int, int]:
    cols = min(max_cols, max(n, 1))
    return math.ceil(max(n, 1) / cols), cols
