"""The reliability table of docs/reliability.md, measured: `python scripts/fault_table.py [--tries N]`.

Each row attacks a real run (subprocesses of the `tolerance` CLI on the reference vehicle, small
campaigns) and counts the bad outcomes: non-finite runs passing the gate, damaged checkpoints
used, mixed directories from concurrent runs, tracebacks over the fault list, processes left
after a kill, the US 1976 density's errors, and the rows of issue 24 (scripts/fault_attacks.py:
result files bound to their manifest, folders the tool must not delete, external models,
the preflight's sizes and inputs, hostile documents). Takes a few minutes on two cores;
`--issue-24` runs only those.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import psutil
import yaml
from fault_attacks import issue_24_rows

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "configs" / "reference-1969.yaml"
BLOCK = 4096
BASE = {"name": "fault", "vehicle": str(REFERENCE), "samples": 4 * BLOCK, "seed": 7, "chunk_size": BLOCK,
        "tolerances": {"asymmetry.cn0": {"dist": "normal", "mean": 0.0002, "std": 0.0002},
                       "entry.roll_rate_rad_s": {"dist": "truncnormal", "mean": 12.56, "std": 1.0, "low": 8.0, "high": 18.0}},
        "models": {"screen": "analytical", "truth": None}, "gate": {"max_lockin_probability": 0.5, "confidence": 0.95}}  # fmt: skip
# Tolerances that drive the physics out of what it can represent (the review's and more).
NON_FINITE = [
    {"aero.table.0.cma_per_rad": {"dist": "uniform", "low": -1e-300, "high": -1e-301}},
    {"asymmetry.cn0": {"dist": "normal", "mean": -1e308, "std": 0.00015}},
    {"asymmetry.cm0": {"dist": "normal", "mean": 1e300, "std": 1e299}},
    {"mass.mass_slug": {"dist": "uniform", "low": 1e-12, "high": 1e-9}},
    {"aero.table.0.cna_per_rad": {"dist": "uniform", "low": 1e290, "high": 1e300}},
    {"entry.roll_rate_rad_s": {"dist": "normal", "mean": 0.0, "std": 1e306}},
    {"asymmetry.cg_offset": {"dist": "polar", "radius": {"dist": "lognormal", "median": 1.0, "sigma": 300.0}}},
    {"mass.reference_area_ft2": {"dist": "uniform", "low": 1e-300, "high": 1e-299}},
]


def cli(*argv, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tolerance.cli", *map(str, argv)], capture_output=True, text=True,
                          timeout=600, **kwargs)  # fmt: skip


def campaign(folder: Path, name: str = "c.yaml", **changes) -> Path:
    path = folder / name
    path.write_text(yaml.safe_dump({**BASE, **changes}))
    return path


def tables(run_dir: Path) -> list[pd.DataFrame]:
    return [pd.read_parquet(run_dir / n) for n in ("samples.parquet", "lockin.parquet")]


def same(a: Path, b: Path) -> bool:
    return all(x.equals(y) for x, y in zip(tables(a), tables(b)))


def non_finite_passing(tmp: Path) -> tuple[int, int]:
    passed = 0
    for i, tolerances in enumerate(NON_FINITE):
        out = tmp / f"nf{i}"
        cli("run", campaign(tmp, f"nf{i}.yaml", tolerances=tolerances), "--out", out)
        gate = cli("gate", out)
        if gate.returncode == 0:
            samples = pd.read_parquet(out / "samples.parquet").select_dtypes("number").drop(columns="first_resonance_s")
            passed += int(not np.isfinite(samples.to_numpy()).all())
    return passed, len(NON_FINITE)


def damaged_chunks_used(tmp: Path, tries: int) -> tuple[int, int]:
    path = campaign(tmp)
    cli("run", path, "--out", tmp / "clean", "--keep-chunks")
    rng, used = random.Random(1), 0
    kinds = ["16 bytes", "copy of another", "garbage page", "truncated", "record missing", "copy with record"]
    for k in range(tries):
        out = tmp / f"damaged{k}"
        shutil.copytree(tmp / "clean", out)
        manifest = json.loads((out / "manifest.json").read_text())  # as a run killed after its chunks: not complete
        (out / "manifest.json").write_text(json.dumps(manifest | {"status": "running"}))
        i = rng.randrange(4)
        chunk, other = out / "chunks" / f"{i:05d}.parquet", out / "chunks" / f"{(i + 1) % 4:05d}.parquet"
        kind = kinds[k % len(kinds)]
        if kind in ("16 bytes", "garbage page"):
            with open(chunk, "r+b") as f:
                f.seek(rng.randrange(chunk.stat().st_size - 64))
                f.write(os.urandom(16 if kind == "16 bytes" else 64))
        elif kind.startswith("copy"):
            shutil.copyfile(other, chunk)
            if kind == "copy with record":
                shutil.copyfile(other.with_suffix(".json"), chunk.with_suffix(".json"))
        elif kind == "truncated":
            os.truncate(chunk, chunk.stat().st_size // 2)
        else:
            chunk.with_suffix(".json").unlink()
        done = cli("run", path, "--out", out, "--resume")
        used += int(done.returncode != 0 or "is not used" not in done.stderr or not same(tmp / "clean", out))
    return used, tries


def mixed_directories(tmp: Path, tries: int) -> tuple[int, int, int]:
    mixed = both_ran = 0
    path = campaign(tmp, samples=12 * BLOCK)
    for k in range(tries):
        out = tmp / f"shared{k}"
        procs = [subprocess.Popen([sys.executable, "-m", "tolerance.cli", "run", str(path), "--out", str(out), "--seed", str(s),
                                   "--keep-chunks"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) for s in (1, 2)]  # fmt: skip
        codes = [p.wait() for p in procs]
        both_ran += int(codes == [0, 0])
        manifest = json.loads((out / "manifest.json").read_text())
        hashes = {json.loads(r.read_text())["config_hash"] for r in (out / "chunks").glob("*.json")}
        mixed += int(hashes != {manifest["config_hash"]} or cli("gate", out).returncode not in (0, 1))
    return mixed, both_ran, tries


def fault_list(tmp: Path) -> tuple[int, int, list[str]]:
    """The review's list of inputs and states that gave tracebacks: (tracebacks, cases, failures)."""
    done_dir = tmp / "done"
    cli("run", campaign(tmp, "done.yaml"), "--out", done_dir, "--keep-chunks")
    int_hash = tmp / "int-hash"
    shutil.copytree(done_dir, int_hash)
    manifest = json.loads((int_hash / "manifest.json").read_text())
    (int_hash / "manifest.json").write_text(json.dumps({**manifest, "config_hash": 1234}))
    chunks_file = tmp / "chunks-file"
    shutil.copytree(done_dir, chunks_file)
    shutil.rmtree(chunks_file / "chunks")
    (chunks_file / "chunks").write_text("x")
    dup = tmp / "dup.yaml"
    dup.write_text(yaml.safe_dump(BASE) + "seed: 8\n")
    cases = {
        "integer config_hash": ["run", campaign(tmp, "done.yaml"), "--out", int_hash, "--resume"],
        "chunks is a file": ["run", campaign(tmp, "done.yaml"), "--out", chunks_file, "--resume"],
        "nested lists in tables.by": ["run", campaign(tmp, "nl.yaml", tables=[{"by": [["asymmetry.cn0"]]}]), "--out", tmp / "n1"],
        "roll step 1e-7": ["run", campaign(tmp, "rs.yaml", set={"numerics.roll_step_s": 1e-7}), "--out", tmp / "n2"],
        "1e9 bins": ["run", campaign(tmp, "bins.yaml", tables=[{"by": "asymmetry.cn0", "bins": 10**9}]), "--out", tmp / "n3"],
        "1e12 samples": ["run", campaign(tmp, "big.yaml", samples=10**12), "--out", tmp / "n4"],
        "simulate mass 1e-9": ["simulate", REFERENCE, "--set", "mass.mass_slug=1e-9"],
        "duplicate YAML key": ["run", dup, "--out", tmp / "n5"],
        "tolerance on classifier": ["run", campaign(tmp, "cl.yaml", tolerances={"classifier.lock_floor": {
            "dist": "uniform", "low": 0.8, "high": 0.9}}), "--out", tmp / "n6"],
        "scheduler unreachable": ["run", campaign(tmp, "dk.yaml"), "--out", tmp / "n7", "--backend", "dask",
                                  "--scheduler", "tcp://127.0.0.1:9"],
    }  # fmt: skip
    failures = []
    for name, argv in cases.items():
        done = cli(*argv)
        if done.returncode != 2 or "Traceback" in done.stderr or done.stderr.count("\n") != 1:
            failures.append(f"{name}: exit {done.returncode}: {done.stderr[-300:]}")
    return len(failures), len(cases), failures


def processes_left(tmp: Path, sig: int) -> int:
    out = tmp / f"kill{sig}"
    proc = subprocess.Popen([sys.executable, "-m", "tolerance.cli", "run", str(campaign(tmp, samples=40 * BLOCK)), "--out",
                             str(out), "--jobs", "2"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    parent, children = psutil.Process(proc.pid), []
    while proc.poll() is None and not (len(children) >= 3 and list(out.glob("chunks/*.json"))):
        children = parent.children(recursive=True)
        time.sleep(0.05)
    proc.send_signal(sig)
    proc.wait()
    time.sleep(5)
    alive = [c for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
    for c in alive:
        c.kill()
    return len(alive)


def density_errors() -> dict[str, float]:
    sys.path.insert(0, str(ROOT))
    from tests.unit.test_atmosphere import TABLE_ABOVE_86_KM
    from tolerance.physics.atmosphere import standard_density_slug_ft3
    from tolerance.units import FT_PER_M, SLUG_FT3_PER_KG_M3

    z = np.array(sorted(TABLE_ABOVE_86_KM), dtype=float)
    ours = standard_density_slug_ft3(z * 1e3 * FT_PER_M) / SLUG_FT3_PER_KG_M3
    table = np.array([TABLE_ABOVE_86_KM[k][0] for k in sorted(TABLE_ABOVE_86_KM)])
    out = {"vs the standard's table, 86-1000 km": float(np.max(np.abs(ours / table - 1)))}
    try:
        import ussa1976
    except ImportError:
        return out
    low = np.linspace(0.0, 85990.0, 861)
    theirs = ussa1976.compute(z=low, variables=["rho"])["rho"].values
    out["vs ussa1976, 0-86 km"] = float(np.max(np.abs(standard_density_slug_ft3(low * FT_PER_M) / SLUG_FT3_PER_KG_M3 / theirs - 1)))
    above = ussa1976.compute(z=z * 1e3, variables=["rho"])["rho"].values
    out["ussa1976 vs the standard's table, 86-1000 km"] = float(np.max(np.abs(above / table - 1)))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tries", type=int, default=24, help="damaged chunks (concurrent runs: a quarter as many)")
    parser.add_argument("--issue-24", action="store_true", help="only the rows of issue 24 (scripts/fault_attacks.py)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        if args.issue_24:
            rows = issue_24_rows(tmp, BASE)
            print("| measure | result |\n|---|---|")
            print("\n".join(f"| {k} | {v} |" for k, v in rows))
            return
        rows = [
            ("non-finite runs passing the gate", "%d of %d" % non_finite_passing(tmp)),
            ("damaged chunks used", "%d of %d" % damaged_chunks_used(tmp, args.tries)),
            ("mixed directories (both runs exit 0) from concurrent runs", "%d (%d) of %d" % mixed_directories(tmp, max(1, args.tries // 4))),
        ]  # fmt: skip
        tracebacks, cases, failures = fault_list(tmp)
        rows.append(("tracebacks or exit codes other than 2 over the fault list", f"{tracebacks} of {cases}"))
        rows += [(f"processes left 5 s after {signal.Signals(s).name} of `run --jobs 2`", str(processes_left(tmp, s)))
                 for s in (signal.SIGTERM, signal.SIGKILL)]  # fmt: skip
        rows += [(f"US 1976 density, largest relative error {k}", f"{v:.2e}") for k, v in density_errors().items()]
        rows += issue_24_rows(tmp, BASE)
    print("| measure | result |\n|---|---|")
    print("\n".join(f"| {k} | {v} |" for k, v in rows))
    for failure in failures:
        print("  ", failure)


if __name__ == "__main__":
    main()
