"""`tolerance report RUN_DIR`: the campaign report, index.html and its PNGs, from a run directory.

Everything is read and rendered in memory first, then the folder is swapped into place
(tolerance.report.publish): bad input is a SpecError with nothing written. Cost on a
1,000,000-vehicle run: parquet reads of the needed columns only, scatter plots of a seeded
subsample, histograms binned with numpy on all samples, and a dozen single-vehicle re-flights.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import pandas as pd
from tolerance.report.page import campaign_page

from tolerance import __version__
from tolerance.campaign import integrity
from tolerance.campaign import lockin_table as lt
from tolerance.models.batch import flight_conditions, make_batch
from tolerance.models import get_model
from tolerance.physics.classify import CLASSES
from tolerance.physics.criteria import modified_trim_angle, modified_trim_orientation
from tolerance.physics.offset_frame import rotate_to_offset_frame
from tolerance.report import figures
from tolerance.report.fidelity import headline, labels, strata_rows, truth_agreement, truth_sections
from tolerance.report.publish import check_target, png_bytes, publish
from tolerance.report.run_data import RunData, is_weighted, load_run
from tolerance.report.rows import LOAD_FACTOR, amount, limit_name, tolerance_rows
from tolerance.report.style import label, pct, pct_range, quantity, smallest_text_pt

SCATTER_POINTS = 20_000
PER_CLASS = 2  # representative samples re-flown per roll class
HISTOGRAM_BINS = 80


def subsample(n: int, size: int, seed: int) -> np.ndarray:
    """Sorted rows of a uniform random subsample (all rows when n <= size), seeded."""
    if n <= size:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, size=size, replace=False))


def _batch(run: RunData, rows: np.ndarray):
    return make_batch(run.vehicle, {f: run.samples[f].to_numpy()[rows] for f in run.campaign.perturbed_fields})


def _cma(run: RunData, batch) -> np.ndarray | float:
    """C_m_alpha for Eq. 23: each vehicle's for constant coefficients; for a Mach table, the
    nominal trajectory's at max q (the paper's rule for Mach-dependent coefficients)."""
    if len(run.vehicle.aero.table) == 1:
        return batch["aero.table.0.cma_per_rad"]
    flight = flight_conditions(make_batch(run.vehicle))
    return float(flight.cma[0, flight.max_q_index()[0]])


def trim_view(run: RunData, rows: np.ndarray) -> pd.DataFrame:
    """Per sampled row: trim moments in the c.g.-offset frame, δ'0 and φ'0 (Eqs. 23-24, deg), outcomes."""
    batch = _batch(run, rows)
    _, cm0, cn0 = rotate_to_offset_frame(batch["asymmetry.cg_offset_y_ft"], batch["asymmetry.cg_offset_z_ft"],
                                         batch["asymmetry.cm0"], batch["asymmetry.cn0"])  # fmt: skip
    picked = run.samples.iloc[rows]
    return pd.DataFrame(
        {
            "cm0": cm0,
            "cn0": cn0,
            "delta0_deg": np.degrees(modified_trim_angle(cm0, cn0, _cma(run, batch))),
            "orientation_deg": np.degrees(modified_trim_orientation(cm0, cn0)),
            "delta_p": picked["delta_p_max_q_rad_s"].to_numpy(),
            "load_factor": picked[LOAD_FACTOR].to_numpy(),
            "roll_class": picked["roll_class"].astype(str).to_numpy(),
        }
    )


def representatives(samples: pd.DataFrame, per_class: int = PER_CLASS) -> dict[str, np.ndarray]:
    """Rows of each class present: the samples at the 1/(k+1) .. k/(k+1) quantiles of the
    class's Δp at max q (the middle of the class, not its extremes)."""
    codes = pd.Categorical(samples["roll_class"], categories=CLASSES).codes  # not 1,000,000 strings compared
    dp = samples["delta_p_max_q_rad_s"].to_numpy()
    out = {}
    for k, name in enumerate(CLASSES):
        rows = np.flatnonzero(codes == k)
        if rows.size:
            at = np.unique(np.round(np.arange(1, per_class + 1) / (per_class + 1) * (rows.size - 1)).astype(int))
            out[name] = rows[np.argpartition(dp[rows], at)[at]]  # the ranks `at` of the class's Δp, without a full sort
    return out


def refly(run: RunData, picks: dict[str, np.ndarray]) -> tuple[dict[str, list], list[dict]]:
    """Histories of the picked rows, re-flown with the screen model from their sampled columns,
    and a check per row that the re-flight gives the stored class and Δp."""
    rows = np.concatenate(list(picks.values()))
    batch, model = _batch(run, rows), get_model(run.campaign.models.screen, run.campaign.models.external)
    panels, checks, k = {}, [], 0
    for name, chosen in picks.items():
        panels[name] = []
        for row in chosen:
            history, outcome = model.simulate(batch, k)
            k += 1
            sample = run.samples.iloc[row]
            panels[name].append((f"sample {sample['sample_id']}: Δp {outcome['delta_p_max_q_rad_s']:+.1f} rad/s", history))
            checks.append({"sample_id": int(sample["sample_id"]), "stored_class": name, "reflown_class": str(outcome["roll_class"]),
                           "stored_delta_p_rad_s": float(sample["delta_p_max_q_rad_s"]),
                           "reflown_delta_p_rad_s": float(outcome["delta_p_max_q_rad_s"]),
                           "t_max_q_s": float(outcome["t_max_q_s"])})  # fmt: skip
    return panels, checks


def _estimate(overall: pd.Series, suffix: str) -> dict:
    """One event's count, probability and bounds from an overall row of lockin.parquet."""
    key = suffix.lstrip("_") or "lockin"
    return {"events": int(overall[f"n_{key}"]), "p": float(overall[f"p_{key}"]), "low": float(overall[f"ci_low{suffix}"]),
            "high": float(overall[f"ci_high{suffix}"])}  # fmt: skip


def _outcome_row(run: RunData, name: str, suffix: str, roll_class: str | None = None) -> dict:
    truth = run.truth_overall
    return {"name": name, "key": roll_class, "screen": _estimate(run.overall, suffix),
            "truth": None if truth is None else _estimate(truth, suffix)}  # fmt: skip


def summary_rows(run: RunData) -> tuple[list[dict], list[dict]]:
    """(bad outcomes: lock-in and each limit; each roll class): counts and bounds of the screen
    (`screen`, every vehicle) and of the truth (`truth`: in its runs, at its fidelity; or None)."""
    bad = [_outcome_row(run, "persistent lock-in (gated)", "")]
    bad += [_outcome_row(run, limit_name(k, v), f"_{k}") for k, v in run.campaign.limits.items()]
    return bad, [_outcome_row(run, label(c), f"_class_{c}", c) for c in CLASSES]


def _slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")


def two_way_figure(rows: pd.DataFrame, cx: str, cy: str, confidence: float, vehicle, model: str = ""):
    """Heat maps of one two-way table's cells (rows of lockin.parquet, row-major: cx slow, cy fast)
    at the fidelity of `model`."""
    nx = np.unique(rows[f"{cx}_low"]).size

    def grid(column):  # (n_y, n_x)
        return rows[column].to_numpy().reshape(nx, -1).T

    return figures.table_heatmap(grid("p_lockin"), grid("ci_high"), (grid(f"{cx}_low")[0], grid(f"{cx}_high")[0]),
                                 (grid(f"{cy}_low")[:, 0], grid(f"{cy}_high")[:, 0]), quantity(cx, vehicle), quantity(cy, vehicle),
                                 confidence, model)  # fmt: skip


def table_figures(run: RunData) -> list[tuple[str, str, object]]:
    """(file name, caption, figure) per probability table of the campaign."""
    confidence, out = run.campaign.gate.confidence, []
    screen = f"the screen's ({labels(run)[0]})" if run.truth is not None else labels(run)[0]
    for spec in run.campaign.tables:
        rows = lt.select(run.tables, spec.name)
        columns = [run.campaign.column_of(p) for p in spec.by]
        if len(columns) == 1:
            c = columns[0]
            fig = figures.table_probability(rows[f"{c}_low"].to_numpy(), rows[f"{c}_high"].to_numpy(), rows["p_lockin"].to_numpy(),
                                            rows["ci_low"].to_numpy(), rows["ci_high"].to_numpy(), quantity(c, run.vehicle),
                                            confidence, float(run.overall["p_lockin"]), screen)  # fmt: skip
        else:
            fig = two_way_figure(rows, *columns, confidence, run.vehicle, screen)
        axes = " and ".join(f"{c} ({quantity(c, run.vehicle).words})" for c in columns)
        caption = f"P(persistent lock-in) by {axes}: {len(rows)} cells of about {int(rows['n'].mean()):,} samples, bin edges at sample quantiles."
        out.append((f"table-{_slug(spec.name)}.png", caption, fig))
    return out


def exceedance(run: RunData, column: str, threshold: float) -> str:
    """A limit's legend: its probability at the truth's fidelity when the run has one, the screen's beside it."""
    row = _outcome_row(run, "", f"_{column}")
    screen, truth = (None if e is None else f"{pct(e['p'])} ({pct_range(e['low'], e['high'])})" for e in (row["screen"], row["truth"]))
    text = f"limit {amount(column, threshold)}: P(exceed) = "
    return text + (screen if truth is None else f"{truth} at {labels(run)[1]} fidelity; screen {screen}")


def distribution_figure(run: RunData):
    """Histograms of the maximum load factor and every limited column over all samples (the
    screen's figures), limits marked."""
    panels = []
    for column in dict.fromkeys([LOAD_FACTOR, *run.campaign.limits]):
        values = run.samples[column].to_numpy(dtype=float)
        values = values[np.isfinite(values)]
        limits = [(v, exceedance(run, k, v)) for k, v in run.campaign.limits.items() if k == column]
        top = max([values.max(initial=0.0)] + [1.05 * v for v, _ in limits])
        counts, edges = np.histogram(values, bins=HISTOGRAM_BINS, range=(values.min(initial=0.0), top))
        panels.append((quantity(column), counts, edges, limits))
    return figures.outcome_distributions(panels, labels(run)[0])


def build_report(run_dir: Path, out: Path | None = None) -> dict:
    """Write the report of run_dir into `out` (default RUN_DIR/report); returns what was written."""
    started = time.perf_counter()
    checked = integrity.checked_run(Path(run_dir))
    if is_weighted(checked.manifest):  # imported here: the weighted report builds on this module's rows
        from tolerance.report.weighted import build_weighted_report

        return build_weighted_report(Path(run_dir), checked, out)
    run = load_run(Path(run_dir), checked)
    out = check_target(Path(run_dir) / "report" if out is None else out)
    t_read = time.perf_counter()
    n, seed = len(run.samples), run.campaign.seed
    rows = subsample(n, SCATTER_POINTS, seed)
    shown = f"{rows.size:,} of {n:,} samples shown" + (f" (uniform random subsample, seed {seed})" if rows.size < n else "")
    view = trim_view(run, rows)
    panels, checks = refly(run, representatives(run.samples))
    t_max_q = float(np.median([c["t_max_q_s"] for c in checks]))
    t_physics = time.perf_counter()

    flown_by = labels(run)[0]

    def trim(column, text):
        return figures.trim_response(view["delta0_deg"], view["orientation_deg"], view[column], text, shown)

    blocks = [
        *truth_sections(run),
        ("histories", "Roll histories of representative samples",
         f"{PER_CLASS} samples per roll class present (at the 1/3 and 2/3 points of the class's Δp ranking), re-flown with "
         f"the screen ({flown_by}) from their sampled columns, beside p_cr (the paper's Fig. 4).",
         [("histories.png", "Roll rate and critical roll rate against time.", figures.roll_histories(panels, flown_by, t_max_q))]),
        ("asymmetry", "Roll-rate change against the asymmetries",
         f"Δp at max q against C_n0 and C_m0 in the frame of the c.g. offset (offset along +Y), coloured by class "
         f"(the paper's Figs. 3 and 6); Δp and classes of the screen ({flown_by}).",
         [("asymmetry.png", "Δp at max q against the trim moments.",
           figures.delta_p_vs_asymmetry(view["cn0"].to_numpy(), view["cm0"].to_numpy(), view["delta_p"].to_numpy(),
                                        view["roll_class"].to_numpy(), shown,
                                        (quantity("asymmetry.cn0", run.vehicle), quantity("asymmetry.cm0", run.vehicle)),
                                        stands_for=run.samples["roll_class"].astype(str).value_counts().to_dict()))]),
        ("tables", "Lock-in probability by tolerance bin",
         f"Each table of the campaign: P(persistent lock-in) per bin with its one-sided Clopper-Pearson bounds, at the screen's "
         f"fidelity ({flown_by}, every vehicle{'; the truth runs are too few to bin' if run.truth is not None else ''}).",
         table_figures(run)),
        ("trim", "Trim magnitude and orientation",
         "Against the modified trim δ'0 (Eq. 23) and its orientation φ'0 (Eq. 24) relative to the sampled c.g. offset "
         f"(the paper's Figs. 7 and 8), the responses of the screen ({flown_by}). C_mα is each vehicle's (constant "
         "coefficients) or the nominal one at max q.",
         [("trim-delta-p.png", "Roll-rate change by max q.", trim("delta_p", quantity("delta_p_max_q_rad_s").axis())),
          ("trim-load-factor.png", "Maximum lateral load factor.", trim("load_factor", quantity(LOAD_FACTOR).axis()))]),
        ("loads", "Load factor and limited outcomes",
         f"Distribution over all samples (the screen's, {flown_by}); each limit marked with its exceedance.",
         [("distributions.png", "Histograms of the maximum load factor and every limited column.", distribution_figure(run))]),
    ]  # fmt: skip
    blocks = [block for block in blocks if block[-1]]  # a section without figures (no tables) is left out
    t_figures = time.perf_counter()

    files, text_pt = {}, {}
    for *_, items in blocks:
        for name, _, fig in items:
            files[name] = png_bytes(fig)
            text_pt[name] = smallest_text_pt(fig)
    sections = [{"id": k, "title": t, "text": x, "images": [(f, c) for f, c, _ in items]} for k, t, x, items in blocks]
    bad, classes = summary_rows(run)
    mismatched = [c for c in checks if c["stored_class"] != c["reflown_class"]]
    files["index.html"] = campaign_page(run=run, headline=headline(run), bad=bad, classes=classes, tolerances=tolerance_rows(run),
                                        sections=sections, strata=None if run.truth is None else strata_rows(run), mismatched=mismatched,
                                        agreement=truth_agreement(run), labels=labels(run), version=__version__).encode()  # fmt: skip
    t_render = time.perf_counter()
    record = {
        "tool": "tolerance",
        "kind": "campaign report",
        "version": __version__,
        "run_dir": str(run.run_dir),
        "campaign": run.campaign.name,
        "config_hash": run.manifest["config_hash"],
        "samples": n,
        "scatter_points": int(rows.size),
        "scatter_seed": seed,
        "files": sorted(files),
        "smallest_text_pt": text_pt,  # per figure, for checks of the size text is shown at
        "verdict": run.verdict.line,
        "representatives": checks,
    }
    publish(out, files, record)
    done = time.perf_counter()
    timings = {"read_s": t_read - started, "refly_s": t_physics - t_read, "figures_s": t_figures - t_physics,
               "render_s": t_render - t_figures, "write_s": done - t_render, "total_s": done - started}  # fmt: skip
    return {"out": str(out), **record, "timings_s": timings}
