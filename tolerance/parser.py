"""The `tolerance` command line's arguments: one subcommand per command of tolerance.cli, every
option with its default in its help line."""

from __future__ import annotations

import argparse
from pathlib import Path

from tolerance import __version__


CAMPAIGN_FILE = "campaign file (YAML), e.g. configs/baseline-tolerances.yaml"
# Examples of --set, by what the command reads (each works as written: tests/integration/test_messages.py)
VEHICLE_SET = "e.g. asymmetry.cn0=0.0003"
CAMPAIGN_SET = "e.g. samples=10000, tolerances.asymmetry.cn0.std=0.0002 or set.asymmetry.cn0=0.0003 (a vehicle's field)"
EITHER_SET = ("e.g. asymmetry.cn0=0.0003 for a vehicle; samples=10000, tolerances.asymmetry.cn0.std=0.0002 or "
              "set.asymmetry.cn0=0.0003 for a campaign")  # fmt: skip


def _common(p: argparse.ArgumentParser, config: str | None = "vehicle config (YAML)", settable: bool = True,
            example: str = VEHICLE_SET) -> None:  # fmt: skip
    """The config argument (with its help line), --set (for commands that read a config) and --json."""
    if config:
        p.add_argument("config", type=Path, help=config)
    if settable:
        p.add_argument("--set", action="append", metavar="PATH=VALUE",
                       help=f"override any field of the config by its dotted path, {example} (repeatable)")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout instead of text")


def _command(sub, name: str, summary: str, description: str) -> argparse.ArgumentParser:
    """A subcommand: `summary` in the command list, `description` at the top of its --help."""
    return sub.add_parser(name, help=summary, description=f"{summary[0].upper()}{summary[1:]}. {description}")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tolerance",
        description="Manufacturing tolerances that keep a spinning re-entry vehicle out of persistent roll resonance."
        " Exit codes: 0 success, 1 a FAIL verdict of `gate`, 2 bad input or an unusable file.",
    )
    parser.add_argument("--version", action="version", version=f"tolerance {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    from tolerance.models import DEFAULT_MODEL, model_names

    models = model_names()
    model_help = f"roll model: {', '.join(models)} (default {DEFAULT_MODEL})"

    p = _command(sub, "validate", "check a vehicle config or a campaign file (exit 0, or 2 naming the bad field)",
                 "A campaign is checked with its vehicle (after the campaign's `set`); its samples, tolerances"
                 " and vehicle are printed. Nothing is run or written.")  # fmt: skip
    _common(p, config="vehicle config or campaign file (YAML)", example=EITHER_SET)

    p = _command(sub, "simulate", "one vehicle: its roll history and outcome",
                 "Prints the roll class and the figures at max q; --out writes the time history.")  # fmt: skip
    _common(p)
    p.add_argument("--out", metavar="FILE", help="write the history to FILE (.parquet or .csv; default: not written)")
    p.add_argument("--model", choices=models, default=DEFAULT_MODEL, help=model_help)

    p = _command(sub, "critical", "critical asymmetry by bisection on the roll class, beside Eq. 31/36",
                 "The smallest trim moment that holds the roll at resonance, with the closed-form criterion"
                 " at max q (docs/physics.md).")  # fmt: skip
    _common(p)
    p.add_argument("--plane", choices=["in", "out"], required=True,
                   help="in: C_m0 = 0, the smallest C_n0 that locks in; out: C_n0 = 0, the smallest |C_m0| that is held")  # fmt: skip
    p.add_argument("--model", choices=models, default=DEFAULT_MODEL, help=model_help)

    p = _command(sub, "run", "a Monte Carlo tolerance campaign: screen on every sample, truth runs, lock-in tables",
                 "Writes samples.parquet, lockin.parquet, truth.parquet and manifest.json into the run directory"
                 " (README, 'Tolerance campaigns').")  # fmt: skip
    _common(p, config=CAMPAIGN_FILE, example=CAMPAIGN_SET)
    p.add_argument("--out", metavar="DIR", help="run directory (default runs/<campaign name>)")
    p.add_argument("--jobs", type=int, default=1,
                   help="chunks at a time: this process and N - 1 workers (loky); results do not depend on it (default 1)")
    p.add_argument("--samples", type=int, help="override the campaign's samples (default: the campaign's)")
    p.add_argument("--seed", type=int, help="override the campaign's seed (default: the campaign's)")
    p.add_argument("--resume", action="store_true",
                   help="finish an interrupted run in --out (same config and flags); a complete run is left as it is")  # fmt: skip
    p.add_argument("--dry-run", action="store_true",
                   help="print the plan (chunks, models, where it would write) with the time and peak memory estimated"
                   " from a quick calibration on this machine, and write nothing")  # fmt: skip
    p.add_argument("--keep-chunks", action="store_true",
                   help="keep RUN_DIR/chunks after a complete run (default: removed; only --resume of an interrupted run uses it)")  # fmt: skip
    p.add_argument("--backend", choices=["loky", "dask"], default="loky",
                   help="where the chunks run: loky (local processes) or dask (a cluster, with --scheduler) (default loky)")  # fmt: skip
    p.add_argument("--scheduler", metavar="ADDR", help="dask scheduler address, e.g. tcp://host:8786, with --backend dask")

    p = _command(sub, "gate", "CI gate on a finished run: exit 0 PASS, 1 FAIL, 2 an unusable run directory",
                 "PASS when the upper confidence bound of P(persistent lock-in) is below the threshold; the truth"
                 " model's probability when the campaign ran one.")  # fmt: skip
    p.add_argument("run_dir", type=Path, help="run directory written by `tolerance run`")
    _common(p, config=None, settable=False)
    p.add_argument("--max-probability", type=float, metavar="P", help="threshold (default: the campaign's gate)")
    p.add_argument("--confidence", type=float, metavar="C", help="confidence of the upper bound (default: the campaign's gate)")
    p.add_argument("--fidelity", choices=["truth", "screen"],
                   help="gate the truth model's probability (the default when the campaign ran one) or the screen's")  # fmt: skip
    p.add_argument("--max-disagreement", type=float, default=0.1, metavar="S",
                   help="at screen fidelity, warn when truth and screen disagree on more than this share of classes (default 0.1)")  # fmt: skip
    p.add_argument("--junit", metavar="FILE", help="also write a JUnit XML report to FILE (default: none)")

    p = _command(sub, "schema", "JSON Schema of a campaign or vehicle file, for editors",
                 "One JSON Schema (draft 2020-12) from the specs, with every field's description; save it and point"
                 " the editor's YAML support at it (README, 'Commands').")  # fmt: skip
    p.add_argument("which", nargs="?", choices=["campaign", "vehicle"], default="campaign",
                   help="which file's schema (default campaign)")  # fmt: skip
    _common(p, config=None, settable=False)

    p = _command(sub, "bench", "vehicles per second of batched runs of each model",
                 "Times the --sizes batches of one model, then every model on one shared trajectory.")  # fmt: skip
    p.add_argument("config", type=Path, nargs="?", default=Path("configs/reference-1969.yaml"),
                   help="vehicle config (default configs/reference-1969.yaml)")  # fmt: skip
    _common(p, config=None)
    p.add_argument("--model", choices=models, default=DEFAULT_MODEL, help=f"model of the --sizes table; {model_help}")
    p.add_argument("--sizes", default="1,1000,100000", help="comma-separated batch sizes (default 1,1000,100000)")
    p.add_argument("--sizes-only", action="store_true", help="only the --sizes table, not every model's figure")

    p = _command(sub, "report", "HTML report (index.html + PNGs) of a finished campaign run",
                 "Self-contained: opens from disk with no server or network.")  # fmt: skip
    p.add_argument("run_dir", type=Path, help="run directory written by `tolerance run`")
    _common(p, config=None, settable=False)
    p.add_argument("--out", metavar="DIR", help="report folder (default RUN_DIR/report)")

    p = _command(sub, "paper", "remake the 1969 paper's figures for the reference vehicle, beside its statements",
                 "The committed copy in reports/paper-1969/ is remade with --out reports/paper-1969.")  # fmt: skip
    _common(p, config=None)
    p.add_argument("--out", metavar="DIR", default="runs/paper-1969", help="folder (default runs/paper-1969)")
    p.add_argument("--config", type=Path, default=Path("configs/reference-1969.yaml"),
                   help="the reference vehicle (default configs/reference-1969.yaml)")  # fmt: skip
    p.add_argument("--mach-config", type=Path, default=Path("configs/reference-1969-mach.yaml"),
                   help="the vehicle with Mach-dependent coefficients, for Fig. 2 (default configs/reference-1969-mach.yaml)")  # fmt: skip
    p.add_argument("--quick", action="store_true", help="coarse sweeps and fewer searches (for tests)")
    p.add_argument("--no-sixdof", action="store_true", help="leave out the 6-DOF curves and Fig. 5")

    campaign_model_help = ("roll model (default: the campaign's truth, traced on the screen and confirmed by a multi-fidelity"
                           " run; without a truth model the screen, or the truth with importance.model: truth)")  # fmt: skip
    p = _command(sub, "allocate", "largest common scale on tolerance widths at which P(lock-in) meets a target",
                 "One importance-sampling run, reweighted, traces P(s) for the named widths times s; a direct run"
                 " confirms s*. Writes allocation.png, curve.csv and report.json to --out (docs/decisions.md).")  # fmt: skip
    _common(p, config=CAMPAIGN_FILE, example=CAMPAIGN_SET)
    p.add_argument("--target", type=float, required=True, metavar="P", help="largest acceptable P(persistent lock-in)")
    p.add_argument("--confidence", type=float, default=0.95, metavar="C", help="confidence of the upper bound (default 0.95)")
    p.add_argument("--scale", action="append", metavar="PATH",
                   help="a width to scale, as the campaign's dotted path, e.g. tolerances.asymmetry.cn0.std"
                   " (repeatable; default: every tolerance)")  # fmt: skip
    p.add_argument("--model", choices=models, help=campaign_model_help)
    p.add_argument("--jobs", type=int, default=1, help="confirming truth runs at a time: this process and N - 1 workers (default 1)")
    p.add_argument("--out", metavar="DIR", help="folder for the figure and the P(s) table (default runs/<campaign name>-allocation;"
                   " the truth's confirming runs go to DIR-truth)")  # fmt: skip

    p = _command(sub, "sensitivity", "which tolerance drives lock-in: Sobol indices and P(lock-in) with each one halved",
                 "First-order and total Sobol indices (SALib) of the lock-in margin and of the lock-in indicator per"
                 " tolerance, with intervals, and P(lock-in) if one width alone were halved (docs/decisions.md).")  # fmt: skip
    _common(p, config=CAMPAIGN_FILE, example=CAMPAIGN_SET)
    p.add_argument("--base-samples", type=int, default=32768, metavar="N",
                   help="N of the Sobol' design, a power of two: N (tolerances + 2) model runs (default 32768)")  # fmt: skip
    p.add_argument("--model", choices=models, help=campaign_model_help)
    p.add_argument("--jobs", type=int, default=1, help="confirming truth runs at a time: this process and N - 1 workers (default 1)")
    p.add_argument("--out", metavar="DIR", help="write the figure of the indices to this folder (default: not written)")

    p = _command(sub, "design", "a design trade study: P(lock-in) and P(any bad outcome) over nominal design values",
                 "Each point of a grid over one or two nominal values (a toleranced field's distribution rides on"
                 " its nominal) is the campaign run with the same sampled tolerances; the answer is the point with"
                 " the least objective, confirmed on fresh vehicles (docs/design.md).")  # fmt: skip
    _common(p, config=CAMPAIGN_FILE, example=CAMPAIGN_SET)
    p.add_argument("--vary", action="append", required=True, metavar="PATH=LOW:HIGH",
                   help="a nominal value of the vehicle to vary, e.g. entry.roll_rate_rad_s=5:60 (1 or 2 of them)")  # fmt: skip
    p.add_argument("--tie", action="append", metavar="FIELD=FACTOR*PATH",
                   help="set FIELD to FACTOR times a varied PATH at every point, e.g. asymmetry.cn0=0.24*asymmetry.cg_offset_y_ft")  # fmt: skip
    p.add_argument("--points", type=int, default=9, metavar="N", help="grid points per variable (default 9)")
    p.add_argument("--samples", type=int, metavar="N", help="vehicles per point (default: the campaign's samples)")
    p.add_argument("--objective", default="p_bad", choices=["p_bad", "p_lockin"],
                   help="what the chosen design minimises: P(any bad outcome), p_bad, or P(lock-in), p_lockin (default p_bad)")  # fmt: skip
    p.add_argument("--refine", action="store_true", help="narrow the best grid point by a golden-section search (one variable)")
    p.add_argument("--jobs", type=int, default=1, metavar="N", help="each point's run's chunks at a time: this process and N - 1 workers (default 1)")
    p.add_argument("--out", metavar="DIR", help="folder of the study (default runs/<campaign name>-design)")
    return parser
