"""Shared look of every report figure and page: the theme, class colours, names of quantities
in words with units, one percent format, new figures.

Figures are matplotlib.figure.Figure objects made without pyplot: they render with Agg
(tolerance.report.publish) whatever backend the session has, and none stays registered in
pyplot's global figure list.
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass

import matplotlib as mpl
import numpy as np
import seaborn as sns
from matplotlib.figure import Figure
from markupsafe import Markup, escape
from matplotlib.text import Text

from tolerance.physics.classify import CLASSES
from tolerance.specs.tolerances import Polar
from tolerance.specs.vehicle import Spec, field_info

# Every text of a figure is at least "small" of this base (8.5 pt): 11.8 px at the report's
# 100 dpi shown 1,000 px wide, 10 px still when the page's column is 850 px wide.
THEME = {**sns.axes_style("whitegrid"), **sns.plotting_context("notebook", font_scale=0.85)}
WIDTH_IN = 10.0  # 1,000 px at the report's 100 dpi: full width of the page's column
# Okabe & Ito's colour-blind-safe set, yellow left out (too faint on white). Persistent
# lock-in and breakout lie side by side in the figures, so they take hues far apart
# (vermillion, sky blue: CIEDE2000 >= 52 also under simulated dichromacy); any two classes
# differ by >= 22 in normal colour vision and >= 10.8 under simulated protan-, deuter- and
# tritanopia (checked by tests/integration/test_report.py).
CLASS_COLORS = {
    "persistent_lockin": "#D55E00",  # vermillion
    "supercritical": "#CC79A7",  # reddish purple
    "breakout": "#56B4E9",  # sky blue
    "roll_through_zero": "#0072B2",  # blue
    "transient": "#009E73",  # bluish green
    "no_resonance": "#E69F00",  # orange
}
NOTE = {"fontsize": "small", "color": "0.35"}

# Units spelled at the end of field and column names, longest first ("_ft_s" before "_s").
UNITS = (("_slug_ft2", "slug·ft²"), ("_slug_ft3", "slug/ft³"), ("_ft_s2", "ft/s²"), ("_ft_s", "ft/s"), ("_ft2", "ft²"),
         ("_rad_s", "rad/s"), ("_per_rad", "1/rad"), ("_slug", "slug"), ("_deg", "deg"), ("_rad", "rad"), ("_ft", "ft"),
         ("_lb", "lb"), ("_s", "s"), ("_g", "g"))  # fmt: skip
DIMENSIONLESS = "–"
WORDS = {"cg": "c.g.", "lockin": "lock-in", "delta p": "Δp", "max q": "at max q", "load factor": "lateral load factor"}
# A field description that starts with the quantity's symbol: "C_n0, trim yawing-moment
# coefficient", "p_i; either sign", "alpha_i (6-DOF only)", "I, pitch inertia about the c.g.".
SYMBOL = re.compile(r"([A-Za-z]+(?:_[A-Za-z0-9]+)*)(?:, (?P<words>.+)|;.*| \(.*)?")
ASIDE = re.compile(r"( per)? \(.*\)$")  # "(< 0: stable)", "per (q d / 2V)"
GREEK = {"alpha": "α", "beta": "β", "gamma": "γ", "delta": "δ", "phi": "φ", "theta": "θ"}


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
    """A roll class or column name for people: 'persistent_lockin' -> 'persistent lock-in'."""
    return _words(name)


def pct(x: float) -> str:
    """Every probability and share of the reports, as a percent to 3 significant digits:
    0.917 -> '91.7%', 0.92 -> '92.0%', 2.4e-5 -> '0.00240%', 1 -> '100%', 0 -> '0%'."""
    return "–" if not math.isfinite(x) else significant(100 * x) + "%"


def significant(x: float, digits: int = 3) -> str:
    """A number to `digits` significant digits, trailing zeros kept, never in e-notation:
    1.0014 -> '1.00', 2.24e-5 -> '0.0000224', 0 -> '0', 100 -> '100'."""
    if x == 0:
        return "0"
    rounded = float(f"{x:.{digits - 1}e}")  # 9.9951 -> 10.0: the decimals follow the rounded value's magnitude
    return f"{rounded:.{max(digits - 1 - math.floor(math.log10(abs(rounded))), 0)}f}"


def pct_range(low: float, high: float) -> str:
    """Bounds as the tables print them: '3.06% – 3.35%'."""
    return f"{pct(low)} – {pct(high)}"


def level(x: float) -> str:
    """A set level, limit or tick (not an estimate) in percent as given: 0.95 -> '95%',
    0.001 -> '0.1%', 0.075 -> '7.5%'."""
    return np.format_float_positional(float(f"{100 * x:.12g}"), trim="-") + "%"


def percent_axis(axis) -> None:
    """Tick labels of a probability axis (values 0..1) in percent."""
    axis.set_major_formatter(mpl.ticker.FuncFormatter(lambda x, _: level(x)))


@dataclass(frozen=True)
class Quantity:
    """A sampled or outcome column for people: words, symbol (or ''), unit ('–': none)."""

    words: str
    symbol: str
    unit: str

    def axis(self, power: int = 0) -> str:
        """'trim yawing-moment coefficient $C_{n0}$ (×10$^{-4}$)', 'c.g. offset radius (ft)'."""
        scale = f"×10$^{{{power}}}$" if power else ""
        unit = " ".join(u for u in (scale, "" if scale and self.unit == DIMENSIONLESS else self.unit) if u)
        return " ".join(w for w in (self.words, _tex(self.symbol)) if w) + f" ({unit})"

    @property
    def html(self) -> Markup:
        """For a page: 'trim yawing-moment coefficient C<sub>n0</sub>'."""
        if not self.symbol:
            return escape(self.words)
        base, *subscript = [GREEK.get(p, p) for p in self.symbol.split("_")]
        symbol = escape(base) + (Markup("<sub>%s</sub>") % "".join(subscript) if subscript else "")
        return escape(self.words) + " " + symbol if self.words else symbol


def quantity(path: str, vehicle: Spec | None = None) -> Quantity:
    """Words and unit of a column: the unit from the name's suffix (UNITS); the words from the
    name, or from the field's description when the name is a bare symbol ("cn0"); the symbol
    from a description that starts with one. A polar tolerance's radius is in its fields' unit."""
    *parents, name = path.split(".")
    key = ".".join(parents)
    if parents and path in Polar.info_columns(key):
        unit = _unit(Polar.fields(key)[0])[1] if name == "radius" else _unit(name)[1]
        return Quantity(f"{_words(parents[-1])} {_words(_unit(name)[0])}", "", unit)
    stem, unit = _unit(name)
    try:
        description = (field_info(vehicle, path).description or "") if vehicle is not None else ""
    except (AttributeError, KeyError, IndexError, ValueError):  # an outcome column, not a vehicle field
        description = ""
    match = SYMBOL.fullmatch(description)
    symbol = match.group(1) if match else ""
    words = _words(stem)
    if "_" not in stem and match and match.group("words"):
        words = ASIDE.sub("", match.group("words"))
    elif stem == symbol.split("_")[0]:  # "alpha_deg" is "alpha_i": the symbol says it
        words = ""
    return Quantity(words, symbol, unit)


def _unit(name: str) -> tuple[str, str]:
    """('roll_rate', 'rad/s') from 'roll_rate_rad_s'; (name, '–') without a unit suffix."""
    for suffix, unit in UNITS:
        if name.endswith(suffix) and len(name) > len(suffix):
            return name[: -len(suffix)], unit
    return name, DIMENSIONLESS


def _words(name: str) -> str:
    text = name.replace("_", " ")
    for short, long in WORDS.items():
        text = re.sub(rf"\b{short}\b", long, text)
    return text


def _tex(symbol: str) -> str:
    """'C_m_alpha' -> '$C_{m_{\\alpha}}$' (nested subscripts), '' -> ''."""
    if not symbol:
        return ""
    parts = [f"\\{p}" if p in GREEK else p for p in symbol.split("_")]
    return "$" + "".join(f"{p}_{{" for p in parts[:-1]) + parts[-1] + "}" * (len(parts) - 1) + "$"


def smallest_text_pt(fig: Figure) -> float:
    """The smallest font size (pt) of the texts drawn in `fig`; call it after rendering, when
    the tick labels exist."""
    texts = fig.findobj(lambda a: isinstance(a, Text) and a.get_visible() and bool(a.get_text()))
    return min(t.get_fontsize() for t in texts if t.axes is None or t.axes.get_visible())


def note(fig: Figure, text: str) -> None:
    """A small grey line above the panels (subsampling, frames, what is marked)."""
    if text:
        fig.suptitle(text, x=0.99, ha="right", **NOTE)


def scatter_by_class(ax, x, y, classes, size: float = 5.0, stands_for: dict[str, float] | None = None) -> None:
    """One scatter layer per roll class present, in CLASSES order, counts in the legend; the
    rarer a class, the higher its layer (a few lock-ins are not hidden under many transients).
    `stands_for`: the vehicles each class's points stand for (all the samples of a subsample's
    class, the summed weights of truth runs), said beside the points shown."""
    classes = np.asarray(classes).astype(str)
    for name in CLASSES:
        mask = classes == name
        if mask.any():
            count = f"{mask.sum():,}" if stands_for is None else f"{mask.sum():,} shown, for {stands_for.get(name, 0):,.0f} vehicles"
            ax.scatter(x[mask], y[mask], s=size, lw=0, alpha=0.6, color=CLASS_COLORS[name], zorder=2.0 + 1.0 / mask.sum(),
                       label=f"{label(name)} ({count})", rasterized=True)  # fmt: skip
    ax.legend(markerscale=2.5, fontsize="small", loc="best")


def power_of_ten(values: np.ndarray) -> int:
    """The power of ten of the largest magnitude (0 for an all-zero array): coefficients of
    order 1e-4 are drawn as multiples of 10^-4, the power in the axis label."""
    largest = float(np.nanmax(np.abs(values), initial=0.0))
    return int(np.floor(np.log10(largest))) if largest > 0 else 0


def sci_axis(ax, which: str = "x") -> None:
    """Coefficients of order 1e-4 with a shared 10^n on the axis rather than long tick labels."""
    ax.ticklabel_format(axis=which, style="sci", scilimits=(-2, 3), useMathText=True)


def grid_shape(n: int, max_cols: int = 3) -> tuple[int, int]:
    cols = min(max_cols, max(n, 1))
    return math.ceil(max(n, 1) / cols), cols
