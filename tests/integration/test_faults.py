"""Faults a run must survive or refuse: damaged checkpoints (recomputed, never used), two runs
into one directory (one is refused, naming the other's pid), kills of the parent (no worker
left behind), a lost Dask scheduler, a full disk, Ctrl-C, non-finite physics (never a class)."""

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pandas as pd
import psutil
import pyarrow.feather as feather
import pytest
from joblib.externals.loky.process_executor import TerminatedWorkerError

from tolerance.campaign import backends, store
from tolerance.cli import main
from tolerance.models import outcome, register, unregister
from tolerance.models.analytical import AnalyticalModel
from tolerance.specs.campaign import SEED_BLOCK

from .test_campaign import assert_same_results, run, write_campaign

CHUNKS = 4


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """A finished run of CHUNKS chunks, chunks kept: (campaign file, run directory)."""
    tmp = tmp_path_factory.mktemp("faults")
    path = write_campaign(tmp, samples=CHUNKS * SEED_BLOCK)
    run(path, tmp / "run", keep_chunks=True)
    return path, tmp / "run"


def interrupted(run_dir):
    """Make a finished run one killed after its chunks (its manifest still says running)."""
    manifest = json.loads((run_dir / store.MANIFEST).read_text())
    (run_dir / store.MANIFEST).write_text(json.dumps({**manifest, "status": "running"}))


def _overwrite(path, offset, data):
    with open(path, "r+b") as f:
        f.seek(offset)
        f.write(data)


def _values_offset(path):
    """Where column 1's values start in a chunk file (Arrow IPC: the buffer as it is in memory)."""
    values = feather.read_table(path).column(1).chunk(0).buffers()[1].to_pybytes()
    return path.read_bytes().index(values[:64])


DAMAGES = {
    "16 bytes overwritten": lambda c, other: _overwrite(c, c.stat().st_size // 2, b"\xa5" * 16),
    "copy of another chunk": lambda c, other: shutil.copyfile(other, c),
    "copy of another chunk and its record": lambda c, other: (
        shutil.copyfile(other, c), shutil.copyfile(store.record_path(other), store.record_path(c))),
    "garbage in a column's values": lambda c, other: _overwrite(c, _values_offset(c) + 8, os.urandom(64)),
    "truncated": lambda c, other: os.truncate(c, c.stat().st_size // 3),
    "record missing": lambda c, other: store.record_path(c).unlink(),
    "record garbled": lambda c, other: store.record_path(c).write_text("{not json"),
}


@pytest.mark.parametrize("damage", DAMAGES)
def test_a_damaged_checkpoint_is_recomputed_never_used(finished_run, tmp_path, capsys, damage):
    path, done = finished_run
    copy = tmp_path / "run"
    shutil.copytree(done, copy)
    interrupted(copy)
    chunk = store.chunk_path(copy, 1)
    DAMAGES[damage](chunk, store.chunk_path(copy, 2))
    assert main(["run", str(path), "--out", str(copy), "--resume", "--keep-chunks"]) == 0
    err = capsys.readouterr().err
    assert f"checkpoint {chunk} is not used" in err and "Traceback" not in err
    assert store.chunk_problem(chunk, SEED_BLOCK, 2 * SEED_BLOCK, json.loads((copy / "manifest.json").read_text())["config_hash"]) is None
    assert_same_results(done, copy)


def test_two_runs_into_one_directory(tmp_path):
    """Started together with different seeds: exactly one runs, the other exits 2 naming its pid."""
    path = write_campaign(tmp_path, samples=8 * SEED_BLOCK)
    out = tmp_path / "shared"
    procs = [subprocess.Popen([sys.executable, "-m", "tolerance.cli", "run", str(path), "--out", str(out), "--seed", str(seed),
                               "--keep-chunks"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) for seed in (1, 2)]  # fmt: skip
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    codes = sorted(code for code, _ in results)
    assert codes == [0, 2], results
    winner = [i for i, (code, _) in enumerate(results) if code == 0][0]
    loser_err = results[1 - winner][1]
    assert "Traceback" not in loser_err
    assert f"pid {procs[winner].pid}" in loser_err or "--resume" in loser_err  # held, or already finished
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete" and manifest["seed"] == winner + 1
    records = [json.loads(p.read_text()) for p in sorted((out / "chunks").glob("*.json"))]
    assert len(records) == 8 and {r["config_hash"] for r in records} == {manifest["config_hash"]}


def test_a_held_lock_is_refused_naming_the_holder(finished_run, tmp_path, capsys):
    path, done = finished_run
    copy = tmp_path / "run"
    shutil.copytree(done, copy)
    holder = subprocess.Popen([sys.executable, "-c", "import fcntl, sys, time; f = open(sys.argv[1], 'w'); "
                               "fcntl.flock(f, fcntl.LOCK_EX); f.write('4242\\n'); f.flush(); print(flush=True); time.sleep(60)",
                               str(copy / store.LOCK)], stdout=subprocess.PIPE, text=True)  # fmt: skip
    try:
        holder.stdout.readline()
        assert main(["run", str(path), "--out", str(copy), "--resume"]) == 2
        assert "in use by another tolerance run (pid 4242)" in capsys.readouterr().err
    finally:
        holder.kill()
        holder.wait()
    assert main(["run", str(path), "--out", str(copy), "--resume"]) == 0  # released with its process


def _workers(children):
    return [c for c in children if "LokyProcess" in " ".join(c.cmdline())]


def _ended(processes, within_s):
    """The processes still running after waiting up to within_s for them to end."""
    deadline = time.time() + within_s
    alive = processes
    while alive and time.time() < deadline:
        time.sleep(0.2)
        alive = [c for c in alive if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
    return alive


KILLS = {  # when the run is killed: (signal, whether a chunk must be written first)
    "SIGTERM mid-run": (signal.SIGTERM, True),
    "SIGKILL mid-run": (signal.SIGKILL, True),
    "SIGKILL as the workers start": (signal.SIGKILL, False),  # their first task comes after the kill
}


@pytest.mark.parametrize("kill", KILLS)
def test_no_worker_outlives_a_killed_run(tmp_path, kill):
    sig, mid_run = KILLS[kill]
    path = write_campaign(tmp_path, samples=40 * SEED_BLOCK)
    out = tmp_path / "run"
    # --jobs 3: this process and two workers
    proc = subprocess.Popen([sys.executable, "-m", "tolerance.cli", "run", str(path), "--out", str(out), "--jobs", "3"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)  # fmt: skip
    parent = psutil.Process(proc.pid)
    deadline, children = time.time() + 120, []
    while time.time() < deadline and proc.poll() is None:
        children = parent.children(recursive=True)
        if len(_workers(children)) >= 2 and (not mid_run or list(out.glob("chunks/*.json"))):
            break
        time.sleep(0.02)
    assert len(_workers(children)) == 2 and proc.poll() is None, "the run ended before it could be killed"
    proc.send_signal(sig)
    code = proc.wait(timeout=60)
    alive = _ended(children, within_s=20)
    for child in alive:
        child.kill()
    assert alive == []
    if sig == signal.SIGTERM:
        err = proc.stderr.read()
        assert code == 143 and "terminated" in err and "--resume" in err and "Traceback" not in err


CLUSTER = """
import sys, time
from dask.distributed import LocalCluster
if __name__ == "__main__":
    cluster = LocalCluster(n_workers=int(sys.argv[1]), threads_per_worker=1, processes=True, dashboard_address=":0")
    print(cluster.scheduler_address, flush=True)
    time.sleep(600)
"""


def _cluster(tmp_path, workers, cwd=None):
    """A LocalCluster in its own process (so that it can be lost with kill -9), its workers in
    folder `cwd` (default this one): (process, address)."""
    script = tmp_path / "cluster.py"
    script.write_text(CLUSTER)
    proc = subprocess.Popen([sys.executable, str(script), str(workers)], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            text=True, start_new_session=True, cwd=cwd)  # fmt: skip
    return proc, proc.stdout.readline().strip()


def test_dask_with_a_relative_out_writes_into_it(tmp_path, monkeypatch):
    """The workers' working directory is not the client's: the chunks still land in --out."""
    pytest.importorskip("dask.distributed")
    path = write_campaign(tmp_path, samples=2 * SEED_BLOCK)
    (tmp_path / "client").mkdir()
    (tmp_path / "workers").mkdir()
    cluster, address = _cluster(tmp_path, 2, cwd=tmp_path / "workers")
    monkeypatch.chdir(tmp_path / "client")
    try:
        code, err = _main_err(["run", str(path), "--out", "run", "--backend", "dask", "--scheduler", address, "--keep-chunks"])
    finally:
        _end(cluster)
    assert code == 0, err
    assert len(list((tmp_path / "client" / "run" / "chunks").glob("*.arrow"))) == 2
    assert not list((tmp_path / "workers").rglob("*.arrow"))
    assert main(["gate", str(tmp_path / "client" / "run")]) in (0, 1)


def _end(proc):
    os.killpg(proc.pid, signal.SIGKILL)  # the scheduler and its workers
    proc.wait()


def test_dask_no_workers_then_lost_scheduler_then_resume(tmp_path, monkeypatch):
    pytest.importorskip("dask.distributed")
    path = write_campaign(tmp_path, samples=12 * SEED_BLOCK)
    out = tmp_path / "run"
    monkeypatch.setattr(backends, "DASK_WAIT_S", 1)
    empty, address = _cluster(tmp_path, 0)
    try:
        code, err = _main_err(["run", str(path), "--out", str(out), "--backend", "dask", "--scheduler", address])
    finally:
        _end(empty)
    assert code == 2 and "has no workers" in err and "--resume" in err

    cluster, address = _cluster(tmp_path, 2)  # one worker thread would make joblib run the chunks locally
    try:
        proc = subprocess.Popen([sys.executable, "-m", "tolerance.cli", "run", str(path), "--out", str(out), "--resume",
                                 "--backend", "dask", "--scheduler", address],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)  # fmt: skip
        deadline = time.time() + 120
        while time.time() < deadline and proc.poll() is None and not list(out.glob("chunks/*.json")):
            time.sleep(0.05)
    finally:
        _end(cluster)  # the scheduler is lost mid-run
    try:
        code, err = proc.wait(timeout=120), proc.stderr.read()
    finally:  # a run that hangs must not outlive its test
        proc.kill()
    assert code == 2 and "Dask cluster failed" in err and "--resume" in err and "Traceback" not in err, err

    cluster, address = _cluster(tmp_path, 2)
    try:
        run(path, out, resume=True, backend="dask", scheduler=address)
    finally:
        _end(cluster)
    run(path, tmp_path / "unbroken")
    assert_same_results(tmp_path / "unbroken", out)


def _main_err(argv):
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(argv)
    return code, err.getvalue()


@pytest.mark.parametrize(
    "exc, code, words",
    [
        (OSError(errno.ENOSPC, "No space left on device", "chunks/00001.arrow"), 2, ["disk is full", "--resume"]),
        (MemoryError(), 2, ["out of memory", "--resume"]),
        (TerminatedWorkerError("A worker process managed by the executor was unexpectedly terminated.\n\nThe exit codes of "
                               "the workers are {SIGKILL(-9)}"), 2, ["worker process was killed", "{SIGKILL(-9)}",
                                                                       "fewer --jobs", "--resume"]),
        (KeyboardInterrupt(), 130, ["interrupted", "--resume"]),
        (ZeroDivisionError("division by zero"), 2, ["internal error", "ZeroDivisionError", "a bug"]),
    ],
    ids=["disk-full", "memory", "worker-killed", "ctrl-c", "bug"],
)
def test_failures_mid_run_are_one_paragraph(finished_run, tmp_path, monkeypatch, exc, code, words):
    path, _ = finished_run
    out = tmp_path / "run"

    def fail(*args, **kwargs):
        raise exc

    monkeypatch.setattr(store, "write_chunk", fail)
    got, err = _main_err(["run", str(path), "--out", str(out)])
    assert got == code and "Traceback" not in err and err.count("\n") == 1, err
    for word in words:
        assert word in err
    assert not list(out.glob("**/.*.tmp")) and json.loads((out / "manifest.json").read_text())["status"] == "running"


class _NaNAbove(AnalyticalModel):
    """The analytical model, except that vehicles with C_n0 in a band of the samples' (never at
    the ends of the range) get a NaN outcome: a failure only the chunk's own check can see."""

    def outcomes(self, batch, flight=None):
        table = super().outcomes(batch, flight)
        band = (batch["asymmetry.cn0"] > 0.0002) & (batch["asymmetry.cn0"] < 0.00021)
        table.loc[band, "p_max_q_rad_s"] = float("nan")
        return table


def test_a_non_finite_outcome_fails_the_run_and_the_gate(finished_run, tmp_path):
    path, _ = finished_run
    register(_NaNAbove())
    try:
        code, err = _main_err(["run", str(path), "--out", str(tmp_path / "run")])
    finally:
        unregister("analytical")
    assert code == 2 and "not finite" in err and "e.g. sample" in err and "p_max_q_rad_s = nan" in err
    written = list((tmp_path / "run").glob("chunks/*.arrow"))
    assert len(written) < CHUNKS and all(store.record_path(p).exists() for p in written)  # not the failing one
    code, err = _main_err(["gate", str(tmp_path / "run")])
    assert code == 2 and "not complete" in err


@pytest.mark.parametrize(
    "key, tolerance, named",
    [
        ("aero.table.0.cma_per_rad", {"dist": "uniform", "low": -1e-300, "high": -1e-301}, "aero.table.0.cma_per_rad"),
        ("asymmetry.cn0", {"dist": "normal", "mean": -1e308, "std": 0.00015}, "asymmetry.cn0"),
        ("asymmetry.cg_offset", {"dist": "polar", "radius": {"dist": "lognormal", "median": 0.001, "sigma": 200.0}},
         "asymmetry.cg_offset"),
    ],
    ids=["cma-underflow", "cn0-overflow", "offset-overflow"],
)  # fmt: skip
def test_inputs_the_physics_cannot_represent_are_refused_before_the_run(tmp_path, key, tolerance, named):
    path = write_campaign(tmp_path, tolerances={key: tolerance}, tables=[], set={})
    code, err = _main_err(["run", str(path), "--out", str(tmp_path / "never")])
    assert code == 2 and f"`tolerances.{named}`" in err and "Traceback" not in err, err
    assert not (tmp_path / "never").exists()


def test_outcome_check_ignores_only_never_reached(tmp_path):
    table = pd.DataFrame({"p_max_q_rad_s": [1.0, 2.0], "first_resonance_s": [float("nan"), 3.0]})
    assert list(outcome.nonfinite(table)) == ["", ""]
