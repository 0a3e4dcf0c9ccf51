"""The README's first run, cold and warm, as a user meets it: the wall time of `tolerance run
configs/baseline-tolerances.yaml` the first time and again, in two settings:

- installed: a fresh copy of this checkout's package and configs (no __pycache__, so the
  kernels' cache folder is new and the carried kernels, tolerance/kernels/, are unpacked into
  it when they match: tolerance.numba_cache), as after `pip install -e .`;
- uncarried: the same on an empty NUMBA_CACHE_DIR, where every kernel compiles.

    python scripts/cold_start.py [--rounds 3] [--json]

Each round makes its own copies; wall and CPU time (user + system, the run and its workers)
of each run, its compile phase (the manifest's compile_s, kernels compiled) and the load
average at its start. A shared machine's load lengthens the walls: compare a round's cold and
warm runs, and take figures for the docs on a quiet machine.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
COMMAND = ("run", "configs/baseline-tolerances.yaml")


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _fresh_copy(into: Path) -> Path:
    """The package and configs, without any cache, in `into`."""
    shutil.copytree(ROOT / "tolerance", into / "tolerance", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(ROOT / "configs", into / "configs")
    return into


def _run(copy: Path, out: str, env: dict) -> dict:
    load = os.getloadavg()[0]
    cpu, start = _children_cpu(), time.perf_counter()
    subprocess.run([sys.executable, "-m", "tolerance.cli", *COMMAND, "--out", out], cwd=copy, env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    wall, cpu = time.perf_counter() - start, _children_cpu() - cpu
    manifest = json.loads((copy / out / "manifest.json").read_text())
    return {"wall_s": round(wall, 2), "cpu_s": round(cpu, 2), "compile_s": round(manifest["timings_s"]["compile_s"], 2),
            "kernels_compiled": manifest["kernels_compiled"], "load": round(load, 2)}  # fmt: skip


def round_of(setting: str) -> dict:
    """One cold run and one warm run of `setting` (installed or uncarried), in fresh copies."""
    with tempfile.TemporaryDirectory(prefix="cold-start-") as work:
        copy = _fresh_copy(Path(work))
        env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "PYTHONPATH")} | {"PYTHONPATH": str(copy)}
        if setting == "uncarried":
            env["NUMBA_CACHE_DIR"] = f"{work}/numba-cache"
        cold = _run(copy, "runs/cold", env)
        warm = _run(copy, "runs/warm", env)
    return {"setting": setting, "cold": cold, "warm": warm, "cold_minus_warm_s": round(cold["wall_s"] - warm["wall_s"], 2)}


def _median_round(rounds: list[dict]) -> dict:
    """The round of the median cold - warm difference (the lower of the middle two)."""
    return sorted(rounds, key=lambda r: r["cold_minus_warm_s"])[(len(rounds) - 1) // 2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--settings", default="installed,uncarried", help="comma-separated, of installed, uncarried")
    parser.add_argument("--json", action="store_true", help="the rounds as JSON, and the median round of each setting")
    args = parser.parse_args()
    rounds = [round_of(s) for _ in range(args.rounds) for s in args.settings.split(",")]
    if args.json:
        median = {s: _median_round([r for r in rounds if r["setting"] == s]) for s in args.settings.split(",")}
        print(json.dumps({"rounds": rounds, "median": median}, indent=1))
        return
    for r in rounds:
        c, w = r["cold"], r["warm"]
        print(f"{r['setting']:10s} cold {c['wall_s']:6.1f} s wall {c['cpu_s']:6.1f} s CPU (compile {c['compile_s']:5.1f} s, "
              f"{c['kernels_compiled']} compiled, load {c['load']}); warm {w['wall_s']:5.1f} s wall {w['cpu_s']:5.1f} s CPU "
              f"(load {w['load']}): cold - warm {r['cold_minus_warm_s']:.1f} s")  # fmt: skip


if __name__ == "__main__":
    main()
