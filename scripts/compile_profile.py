"""Where a cold first run's compilation goes: each numba compilation the run's process makes,
timed from numba's compile events, the outermost ones (kernels and the helpers a kernel's
typing compiles first) with the time of what they compiled inside. Run on an empty cache:

    NUMBA_CACHE_DIR=$(mktemp -d) python scripts/compile_profile.py run configs/baseline-tolerances.yaml --out DIR

The arguments are the `tolerance` command's. The 6-DOF truth's kernels compile in a second
process (campaign.preflight.warm_up) and are not in this table.
"""

from __future__ import annotations

import sys
import time
from collections import defaultdict

import tolerance  # noqa: F401  (first: it sets numba's target, part of the cache's key, before numba starts)
from numba.core import event


class _Timer(event.Listener):
    """Wall time of each compilation, nested ones counted in their outermost one."""

    def __init__(self) -> None:
        self.stack: list[tuple[str, float]] = []
        self.outer: dict[str, list[float]] = defaultdict(list)
        self.count = 0

    def on_start(self, ev) -> None:
        dispatcher = ev.data["dispatcher"]
        self.stack.append((f"{dispatcher.py_func.__module__}.{dispatcher.py_func.__qualname__}", time.perf_counter()))
        self.count += 1

    def on_end(self, ev) -> None:
        name, t0 = self.stack.pop()
        if not self.stack:
            self.outer[name].append(time.perf_counter() - t0)


def main() -> None:
    from tolerance.cli import main as cli

    timer = _Timer()
    t0 = time.perf_counter()
    with event.install_listener("numba:compile", timer):
        try:
            cli(sys.argv[1:])
        except SystemExit:
            pass
    wall = time.perf_counter() - t0
    total = sum(sum(v) for v in timer.outer.values())
    print(f"\n{timer.count} compilations, {total:.1f} s of {wall:.1f} s wall in the outermost ones:")
    for name, times in sorted(timer.outer.items(), key=lambda kv: -sum(kv[1])):
        print(f"{sum(times):7.2f} s  {len(times):3d}x  {name}")


if __name__ == "__main__":
    main()
