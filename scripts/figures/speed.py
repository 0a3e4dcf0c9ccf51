"""Timing figures: machine-dependent, measured on a quiet machine (`python scripts/docs_figures.py
--only speed`) and quoted in one place, the README's speed table. Each names the CPU and its
instruction set (docs/figures.json, `machine`)."""

from __future__ import annotations

import re

from .figure import DERIVED, SPEED, Figure, Step, flat, timings

BASELINE, FULL = "configs/baseline-tolerances.yaml", "configs/full-tolerances.yaml"


def _run(name: str, model: str, command: str, env: dict[str, str] | None = None, report: bool = False) -> Figure:
    """Wall time of a campaign command measured here, beside the tool's own total and phases (and
    the wall time of its report)."""
    steps = (Step(f"{command} --out runs/{name}", shown=False, env=env or {}),)
    steps += (Step(f"tolerance report runs/{name}", shown=False),) if report else ()

    def values(run):
        got = timings(run, run.manifest(f"runs/{name}"))
        return got | {"report_wall_s": run.walls[1]} if report else got

    return Figure(name, model, steps, values, (SPEED,), timing=True)


def _startup(name: str, command: str, repeats: int = 5) -> Figure:
    """The shortest wall time of a few runs of a command that computes nothing (start-up)."""
    steps = tuple(Step(command, shown=False) for _ in range(repeats))
    return Figure(name, "none (start-up)", steps, lambda run: {"wall_s": min(run.walls)}, (SPEED,), timing=True)


def _cold_start(run) -> dict[str, float]:
    """The README's first run after an install (the carried kernels) and without them (an empty
    cache), cold and warm: the round of the median difference of each (scripts/cold_start.py)."""
    best = run.json()["median"]
    runs = {f"{setting}_{when}_{key}": best[setting][when][key] for setting in best for when in ("cold", "warm")
            for key in ("wall_s", "compile_s", "load")}  # fmt: skip
    return runs | {f"{setting}_cold_minus_warm_s": best[setting]["cold_minus_warm_s"] for setting in best}


def _tilt_cost(run) -> dict[str, float]:
    """CPU microseconds a vehicle of the linear and analytical models, with and without a tilt."""
    found = re.findall(r"^(\w+), (none|tilt[^:]*): ([\d.]+) us", run.outputs[-1], flags=re.M)
    return {f"{name}_{'none' if label == 'none' else 'tilt'}_us": float(us) for name, label, us in found}


def _machine(run) -> dict[str, float]:
    """The cores of the machine the bench ran on, as its record says (the speed table names it)."""
    return {"cores": run.record["figures"]["speed-bench"]["machine"]["cores"]}


SPEED_FIGURES: list[Figure] = [
    Figure("speed-bench", "every model", (Step("tolerance bench --json", shown=False),),
           lambda run: flat(run.json()) | {"point_mass_us": 1e6 / run.json()["point_mass_trajectories_per_s"]},
           (SPEED,), timing=True),  # fmt: skip
    _run("speed-baseline", "linear screen, sixdof truth", f"tolerance run {BASELINE}"),
    _run("speed-baseline-cold", "linear screen, sixdof truth", f"tolerance run {BASELINE}",
         {"NUMBA_CACHE_DIR": "numba-cache-empty"}),  # relative: in the fresh scratch directory, a cold cache
    Figure("speed-cold-start", "linear screen, sixdof truth", (Step("python scripts/cold_start.py --rounds 3 --json", shown=False),),
           _cold_start, (SPEED,), timing=True),  # fmt: skip
    _run("speed-baseline-1m", "linear screen, sixdof truth", f"tolerance run {BASELINE} --samples 1000000 --jobs 2", report=True),
    _run("speed-full-1m", "analytical screen (every vehicle its own trajectory)", f"tolerance run {FULL} --samples 1000000 --jobs 2"),
    _run("speed-signoff", "linear screen, sixdof truth (truth_samples: auto)",
         "tolerance run configs/drawing-as-limits.yaml --set models.screen=linear --set models.truth=sixdof "
         "--set models.truth_samples=auto --jobs 2"),  # fmt: skip
    Figure("speed-tilt-cost", "linear and analytical (one shared trajectory, one thread)",
           (Step("python scripts/tilt_cost.py", shown=False, env={"NUMBA_NUM_THREADS": "1"}),), _tilt_cost, (SPEED,), timing=True),
    _startup("speed-help", "tolerance --help"),
    Figure("speed-machine", "none (the machine of the bench's record)", (), _machine, (DERIVED,), after=("speed-bench",)),
    _startup("speed-validate", "tolerance validate configs/baseline-tolerances.yaml"),
]
