"""The campaign figures: runs of the shipped campaigns, their gates, importance sampling,
allocation and sensitivity."""

from __future__ import annotations

import re

from .figure import EXPENSIVE, JSBSIM, QUICK, Figure, Step, flat, grab, lockin

BASELINE, TIGHT = "configs/baseline-tolerances.yaml", "configs/tight-tolerances.yaml"
WIDE = "--samples 20480 --set tolerances.asymmetry.cn0.std=0.0002 --set tolerances.asymmetry.cm0.std=0.0002"
TRIM_AND_OFFSET = ("--scale tolerances.asymmetry.cn0.std --scale tolerances.asymmetry.cm0.std "
                   "--scale tolerances.asymmetry.cg_offset.radius.scale")  # fmt: skip
RUN_TIMING = (r"^\s+[\d.]+ s: ", r"peak RSS", r"report -> ")


def campaign(name: str, model: str, config: str, options: str = "", *, gate: bool = True, shown: bool = False,
             report: bool = False, groups: tuple[str, ...] = (), after: tuple[str, ...] = ()) -> Figure:  # fmt: skip
    """A `tolerance run` into runs/NAME (and its gate): the manifest's figures, the gate's verdict."""
    out = f"runs/{name}"
    run_step = Step((lambda record: f"tolerance run {config} {options(record)} --out {out}") if callable(options)
                    else f"tolerance run {config} {options} --out {out}".replace("  ", " "), shown)  # fmt: skip
    steps = [run_step]
    if gate:
        steps += [Step(f"tolerance gate {out}", shown, (0, 1)), Step(f"tolerance gate {out} --json", False, (0, 1))]
    if report:
        steps.append(Step(f"tolerance report {out}", shown))

    def values(run):
        got = lockin(run.manifest(out))
        if gate:
            verdict = run.json(2)
            got |= {"gate_high": verdict["ci_high"], "gate_pass": verdict["passed"]}
        return got

    return Figure(name, model, tuple(steps), values, groups, quoted="console" if shown else None,
                  timing_lines=RUN_TIMING, after=after)  # fmt: skip


def command_json(name: str, model: str, command, groups: tuple[str, ...] = (), after: tuple[str, ...] = ()) -> Figure:
    """A command with `--json`: every number it prints, by path."""
    return Figure(name, model, (Step(command, shown=False),), lambda run: flat(run.json()), groups, after=after)


def _scaled(record: dict, figure: str, factor: float = 1.0, samples: int = 2000000, screen: str = "") -> str:
    """`--set` of the baseline's trim and offset widths at a recorded allocation's scale."""
    s = record["figures"][figure]["values"]["scale"] * factor
    return (f"--samples {samples} --jobs 2{screen} --set models.truth=null --set tolerances.asymmetry.cn0.std={1.5e-4 * s!r} "
            f"--set tolerances.asymmetry.cm0.std={1.5e-4 * s!r} --set tolerances.asymmetry.cg_offset.radius.scale={1.5e-3 * s!r}")  # fmt: skip


MF_BRUTE = f"{WIDE} --set models.screen=sixdof --set models.truth=null --set chunk_size=4096 --jobs 2"
MF = f"{WIDE} --set models.screen=analytical --set models.truth=sixdof --set models.truth_samples=1000 --jobs 2"
ESTIMATORS = {"this estimator": "this", "proportional stratified": "proportional", "plain Monte Carlo (exact bound)": "plain",
              "MFMC, control variate (normal bound)": "mfmc"}  # fmt: skip


def _mf_compare(run) -> dict[str, float]:
    """docs/multifidelity.md's comparison: the script's checks and table, and how the screen's
    lock-ins and the truth's overlap (from the two runs' samples)."""
    import pandas as pd

    text, got = run.outputs[-1], {}
    for row, key in ESTIMATORS.items():
        cells = re.search(rf"^\| {re.escape(row)} \|(.*)\|$", text, flags=re.M)[1].split("|")
        got |= {f"{key}_{name}": float(cell) for name, cell in zip(("bias", "sd", "high", "coverage"), cells)}
    got |= {"difference": grab(text, r"\|difference\| (\S+)"), "width": grab(text, r"half-width (\S+):"),
            "high": grab(text, r"upper bound (\S+) <"), "plain_mc_high": grab(text, r"with [\d,]+ runs (\S+):")}  # fmt: skip
    screen = pd.read_parquet(run.dir / "runs/mf/samples.parquet", columns=["sample_id", "locked_in"])
    truth = pd.read_parquet(run.dir / "runs/brute/samples.parquet", columns=["sample_id", "locked_in"])
    both = screen.merge(truth, on="sample_id", suffixes=("_screen", "_truth"))
    return got | {"screen_lockins_held_by_truth": both["locked_in_truth"][both["locked_in_screen"]].mean(),
                  "truth_lockins_missed_by_screen": float((both["locked_in_truth"] & ~both["locked_in_screen"]).sum()),
                  "truth_lockins": float(both["locked_in_truth"].sum()),
                  "sd_ratio": got["plain_sd"] / got["this_sd"], "variance_ratio": (got["plain_sd"] / got["this_sd"]) ** 2}  # fmt: skip


def importance(name: str, config: str, options: str) -> Figure:
    """An importance-sampled run: its estimate, and its trust diagnostics (the pilot's lock-ins,
    covered share, predicted CV) from the manifest."""
    out = f"runs/{name}"
    step = Step(f"tolerance run {config} {options} --set method=importance --out {out}", shown=False)
    return Figure(name, "analytical (importance sampling, screen only)", (step,),
                  lambda run: lockin(run.manifest(out)) | flat(run.manifest(out)["lockin"]["diagnostics"], "diagnostics"))  # fmt: skip


ANALYTICAL_ONLY = "--set models.screen=analytical --set models.truth=null"

CAMPAIGNS: list[Figure] = [
    campaign("baseline", "linear screen, sixdof truth", BASELINE, shown=True, report=True),
    Figure("dry-run", "linear screen, sixdof truth (a calibration)", (Step(f"tolerance run {BASELINE} --out runs/baseline --dry-run"),),
           lambda run: {"min_truth_runs": grab(run.outputs[0], r"takes at least ([\d,]+) runs")}, quoted="console",
           timing_lines=(r"estimated", r"kernels:")),  # fmt: skip
    campaign("baseline-analytical", "analytical (screen only)", BASELINE, "--set models.screen=analytical --set models.truth=null"),
    campaign("tight", "linear screen, sixdof truth", TIGHT),
    campaign("drawing-as-parameters", "analytical (screen only)", "configs/drawing-as-parameters.yaml"),
    campaign("drawing-as-limits", "analytical (screen only)", "configs/drawing-as-limits.yaml"),
    importance("tight-importance-analytical", TIGHT, ANALYTICAL_ONLY),
    importance("baseline-importance-analytical", BASELINE, ANALYTICAL_ONLY),
    campaign("tight-importance", "linear (importance sampling of the screen)", TIGHT, "--set method=importance"),
    campaign("baseline-importance", "linear (importance sampling of the screen)", BASELINE, "--set method=importance"),
    campaign("wide-sixdof", "linear screen, sixdof truth", BASELINE, f"{WIDE} --jobs 2 --set models.truth_samples=200", gate=False, groups=(QUICK,)),
    campaign("wide-analytical-sixdof", "analytical screen, sixdof truth", BASELINE,
             f"{WIDE} --jobs 2 --set models.truth_samples=200 --set models.screen=analytical", gate=False),  # fmt: skip
    campaign("wide-jsbsim", "linear screen, jsbsim truth", BASELINE,
             f"{WIDE} --jobs 2 --set models.truth_samples=200 --set models.truth=jsbsim", gate=False, groups=(JSBSIM, EXPENSIVE)),  # fmt: skip
    campaign("wide-analytical-jsbsim", "analytical screen, jsbsim truth", BASELINE,
             f"{WIDE} --jobs 2 --set models.truth_samples=200 --set models.screen=analytical --set models.truth=jsbsim",
             gate=False, groups=(JSBSIM, EXPENSIVE)),  # fmt: skip
    command_json("allocate", "linear (importance sampling of the baseline's screen)",
                 f"tolerance allocate {BASELINE} --target 1e-3 --confidence 0.95 {TRIM_AND_OFFSET} --out runs/allocation --json"),
    campaign("allocate-check", "linear (screen only)", BASELINE, lambda r: _scaled(r, "allocate"), gate=False,
             groups=(EXPENSIVE,), after=("allocate",)),  # fmt: skip
    campaign("allocate-check-looser", "linear (screen only)", BASELINE, lambda r: _scaled(r, "allocate", 1.15), gate=False,
             groups=(EXPENSIVE,), after=("allocate",)),  # fmt: skip
    command_json("allocate-analytical", "analytical (importance sampling of the baseline, confirmed by a direct run)",
                 f"tolerance allocate {BASELINE} --model analytical --target 1e-3 --confidence 0.95 {TRIM_AND_OFFSET} --out runs/allocation --json"),  # fmt: skip
    campaign("allocate-analytical-check", "analytical (screen only)", BASELINE,
             lambda r: _scaled(r, "allocate-analytical", samples=2048000, screen=" --set models.screen=analytical"), gate=False,
             after=("allocate-analytical",)),  # fmt: skip
    command_json("tight-sensitivity-analytical", "analytical (importance sampling, direct runs where reweighting is thin)",
                 f"tolerance sensitivity {TIGHT} {ANALYTICAL_ONLY} --set method=importance --model analytical --base-samples 1024 --json",
                 (EXPENSIVE,)),  # fmt: skip
    command_json("sensitivity", "linear (the baseline's screen)", f"tolerance sensitivity {BASELINE} --out runs/sensitivity --json"),
    campaign("tight-plain", "linear (screen only)", TIGHT, "--samples 3000000 --jobs 2 --set models.truth=null", gate=False,
             groups=(EXPENSIVE,)),  # fmt: skip
    *(campaign(f"tight-importance-seed{seed}", "linear (importance sampling of the screen)", TIGHT,
               f"--set method=importance --seed {seed}", gate=False, groups=(EXPENSIVE,)) for seed in range(1, 13)),  # fmt: skip
    campaign("mf-brute", "sixdof (every vehicle)", BASELINE, MF_BRUTE, gate=False, groups=(EXPENSIVE,)),
    campaign("mf", "analytical screen, sixdof truth", BASELINE, MF, gate=False, groups=(EXPENSIVE,)),
    Figure("mf-compare", "analytical screen, sixdof truth, against sixdof on every vehicle",
           (Step(f"tolerance run {BASELINE} {MF_BRUTE} --out runs/brute", shown=False), Step(f"tolerance run {BASELINE} {MF} --out runs/mf", shown=False),
            Step("python scripts/multifidelity_compare.py runs/mf runs/brute")),
           _mf_compare, (EXPENSIVE,), quoted="stdout"),  # fmt: skip
    campaign("drawing-importance", "analytical (importance sampling)", "configs/drawing-as-limits.yaml",
             "--set method=importance --set importance.max_levels=30", gate=False, groups=(EXPENSIVE,)),  # fmt: skip
    command_json("drawing-allocate", "analytical (importance sampling)",
                 f"tolerance allocate configs/drawing-as-limits.yaml --target 1e-3 --confidence 0.95 {TRIM_AND_OFFSET} --out runs/drawing-allocation --json",
                 (EXPENSIVE,)),  # fmt: skip
]
