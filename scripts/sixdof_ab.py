"""Interleaved A/B of two versions of the 6-DOF kernel in one process: the outcomes compared to
the bit, then process time, old and new in turn (the A/B of docs/batched-kernels.md, "The
6-DOF kernel's loops"; CPU time, best and median of the rounds: a shared machine's load moves
both alike).

    git show COMMIT:tolerance/physics/sixdof.py > /tmp/old_sixdof.py
    NUMBA_NUM_THREADS=1 python scripts/sixdof_ab.py /tmp/old_sixdof.py [--vehicles 256] [--rounds 9]

The old file is imported as a module of its own (it imports this checkout's other physics
modules, so it must be a version whose imports still resolve). Batches: the bench's (random
trim moments on the reference vehicle's one trajectory), the reference vehicle with dispersed
offsets and spin, the Mach-table vehicle with dispersed entry speed and C_m_alpha.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path

import numpy as np

from outcome_digest import spread_columns
from tolerance.bench import _random_asymmetries
from tolerance.models import sixdof as model
from tolerance.models.batch import earth_of, flight_conditions, make_batch
from tolerance.physics import sixdof as current
from tolerance.specs import VehicleConfig, load

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def flight_inputs(config_file: str, columns: dict) -> tuple:
    config = load(VehicleConfig, CONFIGS / config_file, [])
    batch = make_batch(config, columns)
    steps = model.max_q_steps(batch, flight_conditions(batch), config.numerics.sixdof_step_s)
    numerics = config.numerics
    return (*model.inputs(batch), earth_of(batch), numerics.sixdof_step_s, numerics.max_time_s, numerics.end_altitude_ft, steps,
            config.classifier.lock_floor)  # fmt: skip


def batches(n: int) -> dict[str, tuple]:
    spread, mach = spread_columns(n)
    return {"bench": flight_inputs("reference-1969.yaml", _random_asymmetries(n, 1)),
            "reference": flight_inputs("reference-1969.yaml", spread), "mach": flight_inputs("reference-1969-mach.yaml", mach)}


def same(a, b) -> bool:
    equal = all(np.array_equal(x, y, equal_nan=True) for x, y in ((a.obs, b.obs), (a.last_step, b.last_step), (a.max_q_step, b.max_q_step)))
    return equal and (a.history is None or np.array_equal(a.history, b.history, equal_nan=True))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path, help="the old version's tolerance/physics/sixdof.py")
    parser.add_argument("--vehicles", type=int, default=256)
    parser.add_argument("--rounds", type=int, default=9)
    args = parser.parse_args()
    spec = importlib.util.spec_from_file_location("old_sixdof", args.old)
    old = sys.modules["old_sixdof"] = importlib.util.module_from_spec(spec)  # registered: its dataclasses look it up
    spec.loader.exec_module(old)
    cases = batches(args.vehicles)
    for name, inputs in cases.items():
        for stride in (3, 0):
            equal = same(old.integrate_sixdof(*inputs, history_stride=stride), current.integrate_sixdof(*inputs, history_stride=stride))
            print(f"{name}: {'history' if stride else 'figures'} {'equal to the bit' if equal else 'DIFFER'}", flush=True)
    for name in ("bench", "mach"):
        seconds = {"old": [], "new": []}
        for _ in range(args.rounds):
            for label, module in (("old", old), ("new", current)):
                start = time.process_time()
                module.integrate_sixdof(*cases[name])
                seconds[label].append(time.process_time() - start)
        best, median = (min(seconds[k]) for k in ("old", "new")), [float(np.median(seconds[k])) for k in ("old", "new")]
        best = list(best)
        print(f"{name}: {args.vehicles} vehicles, CPU s old {best[0]:.3f} new {best[1]:.3f} (best of {args.rounds}), new/old "
              f"{best[1] / best[0]:.3f}; medians {median[0]:.3f} {median[1]:.3f}, new/old {median[1] / median[0]:.3f}", flush=True)


if __name__ == "__main__":
    main()
