"""A figure of the docs: the commands behind it, the model that produced it, how its values are
read from what the commands print or write, and how much they may move on a rerun."""

from __future__ import annotations

import os
import re
from collections.abc import Callable
from dataclasses import dataclass, field

from .runner import Run, execute

# groups: `quick` figures are rerun by the test; `expensive` ones (minutes to hours) and `speed`
# ones (machine-dependent timings, for a quiet machine) only when asked for by name or group.
# `derived` figures run no command: they compute from other figures' records (`after`) or read
# the shipped configs, and are recomputed whenever the script runs.
QUICK, EXPENSIVE, SPEED, JSBSIM, DERIVED = "quick", "expensive", "speed", "jsbsim", "derived"


@dataclass(frozen=True)
class Step:
    command: str | Callable[[dict], str]  # a callable gets the record (figures measured before it)
    shown: bool = True  # part of the console text the docs quote
    codes: tuple[int, ...] = (0,)
    env: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Figure:
    id: str
    model: str  # the model (or models: screen and truth) that produced it
    steps: tuple[Step, ...]
    values: Callable[[Run], dict[str, float]]
    groups: tuple[str, ...] = ()
    quoted: str | None = None  # "console" (the commands and their output), "stdout" (the last output)
    timing_lines: tuple[str, ...] = ()  # regexes of quoted lines whose numbers depend on the machine
    tolerance: float = 1e-9  # relative change a rerun may show (deterministic from the seed)
    timing: bool = False  # every value is a machine-dependent timing
    after: tuple[str, ...] = ()  # figures whose recorded values its commands use

    def run(self, run: Run, record: dict) -> dict:
        commands, run.record = [], record
        for step in self.steps:
            command = step.command(record) if callable(step.command) else step.command
            commands.append(command)
            execute(run, command, step.shown, step.codes, step.env)
        entry = {"model": self.model, "commands": commands, "groups": list(self.groups),
                 "values": {k: float(v) for k, v in self.values(run).items()},
                 "tolerance": 0.0 if self.timing else self.tolerance, "timing": self.timing}  # fmt: skip
        if self.quoted == "console":
            entry["quoted"] = "\n".join(run.shown)
        elif self.quoted == "stdout":
            entry["quoted"] = run.outputs[-1].rstrip("\n")
        if self.timing:
            entry["values"]["load_1min"] = os.getloadavg()[0]
        if self.timing_lines:
            entry["timing_lines"] = list(self.timing_lines)
        return entry


def grab(text: str, pattern: str, *, group: int = 1) -> float:
    """The number `pattern` captures in `text` (thousands separators and `%` dropped)."""
    match = re.search(pattern, text, flags=re.M)
    if not match:
        raise ValueError(f"{pattern!r} not found in:\n{text}")
    return float(match.group(group).replace(",", "").replace("%", ""))


def lockin(manifest: dict, prefix: str = "") -> dict[str, float]:
    """A run's figures from its manifest: the screen's, the truth's when it has one."""
    screen = manifest["lockin"]
    out = {f"{prefix}p": screen["p_lockin"], f"{prefix}low": screen["ci_low"], f"{prefix}high": screen["ci_high"],
           f"{prefix}n": screen["n"], f"{prefix}model_runs": screen.get("model_runs", screen["n"])}  # fmt: skip
    if "n_lockin" in screen:
        out[f"{prefix}n_lockin"] = screen["n_lockin"]
    for key in ("cv", "ess_events"):
        if screen.get(key) is not None:
            out[f"{prefix}{key}"] = screen[key]
    truth = manifest.get("truth_lockin")
    if truth:
        out |= {f"{prefix}truth_p": truth["p_lockin"], f"{prefix}truth_low": truth["ci_low"],
                f"{prefix}truth_high": truth["ci_high"], f"{prefix}truth_runs": truth["runs"],
                f"{prefix}truth_n_lockin": truth["n_lockin"], f"{prefix}truth_ess": truth["effective_sample_size"]}  # fmt: skip
        if truth.get("sequential"):  # truth_samples: auto: the look it stopped at (1 the first)
            out[f"{prefix}truth_look"] = truth["sequential"]["look"] + 1
        agree = (manifest.get("truth_agreement") or {}).get("classes")
        if agree is not None:
            out[f"{prefix}agree"] = agree
    return out


def timings(run: Run, manifest: dict, wall_index: int = 0) -> dict[str, float]:
    """Wall time of the whole command (as measured here) beside the tool's own total and phases."""
    t = manifest["timings_s"]
    return {"wall_s": run.walls[wall_index], "total_s": t["total_s"], "compile_s": t.get("compile_s") or 0.0,
            "physics_wall_s": t["chunks_wall_s"], "truth_s": t.get("truth_s") or 0.0,
            "aggregate_s": t["aggregate_s"], "peak_rss_mb": manifest["peak_rss_mb"],
            "vehicles_per_s": manifest["vehicles_per_s"]}  # fmt: skip


def flat(value, prefix: str = "") -> dict[str, float]:
    """The numbers of a JSON value, keyed by their path (`a_b_0_c`, dots made `_`); lists of more
    than a few dozen items (curves, histories) are left out."""
    if isinstance(value, bool):
        return {prefix: float(value)} if prefix else {}
    if isinstance(value, (int, float)):
        return {prefix: float(value)} if prefix and value == value else {}
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) and len(value) <= 40 else ()
    out = {}
    for key, item in items:
        out |= flat(item, f"{prefix}_{key}".strip("_").replace(".", "_"))
    return out


def derived(name: str, model: str, after: tuple[str, ...], compute: Callable[[dict], dict[str, float]]) -> Figure:
    """A figure computed from recorded ones: `compute` gets their values by id."""
    return Figure(name, model, (), lambda run: compute({f: run.record["figures"][f]["values"] for f in after}),
                  (DERIVED,), after=after)  # fmt: skip
