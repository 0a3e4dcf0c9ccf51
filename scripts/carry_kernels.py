"""The kernels an install carries (tolerance/kernels/<cpu>.tar.xz, tolerance.numba_cache): the
README's campaigns run on an empty cache with the canonical target of this host
(tolerance.simd.choose_target), their compiled kernels packed with the source's hash, numba's
and Python's versions and the target. Rerun after any change to a file that uses numba (the
archive no longer matches and a first run compiles again: tests/unit/test_numba_cache.py
says so), and commit the archive:

    python scripts/carry_kernels.py

The campaigns run small (their sample counts do not change the kernels they compile).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from tolerance import simd
from tolerance.numba_cache import CARRIED, carry_out, target_now

ROOT = Path(__file__).resolve().parent.parent
# The README's first command (linear screen, 6-DOF truth) and the one-trajectory-per-vehicle campaign.
CAMPAIGNS = (("configs/baseline-tolerances.yaml", "--samples", "20480"), ("configs/full-tolerances.yaml", "--samples", "20480"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=CARRIED, help="folder of the archive (default the package's)")
    args = parser.parse_args()
    simd.choose_target()
    if "NUMBA_CPU_NAME" not in os.environ:
        sys.exit("carry_kernels: this host has no canonical target (tolerance.simd.CANONICAL_AVX2): nothing to carry")
    with tempfile.TemporaryDirectory() as work:
        env = {**os.environ, "NUMBA_CACHE_DIR": f"{work}/cache"}
        for config, *flags in CAMPAIGNS:
            out = f"{work}/{Path(config).stem}"
            subprocess.run([sys.executable, "-m", "tolerance.cli", "run", config, *flags, "--out", out], cwd=ROOT, env=env,
                           check=True, stdout=subprocess.DEVNULL)  # fmt: skip
        args.out.mkdir(parents=True, exist_ok=True)
        archive = args.out / f"{os.environ['NUMBA_CPU_NAME']}.tar.xz"
        packed = carry_out(Path(work) / "cache", archive, target_now())
    print(f"{archive}: {packed} cache files, {archive.stat().st_size / 1e6:.2f} MB, for {target_now()}")


if __name__ == "__main__":
    main()
