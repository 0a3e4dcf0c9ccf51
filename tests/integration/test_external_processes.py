"""An external model stays under the run: a command that starts a grandchild in a session of
its own and hangs is ended, with everything it started, on Ctrl-C of the run (exit 130 within
10 s), on kill -9 of the run (its watchdog), and at its timeout; a file larger than its
max_output_mb ends it. Each kill is checked by looking the processes up in /proc."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from tolerance.models.batch import make_batch
from tolerance.models.external import model as external_model
from tolerance.models.external import ExternalModel
from tolerance.specs.external import ExternalModelSpec
from tolerance.specs.loading import SpecError, load
from tolerance.specs.vehicle import VehicleConfig

from ..conftest import REFERENCE
from .test_campaign import BASE

STARTED_S = 120  # for the run to import, load its kernels and call the model (a loaded machine)
INTERRUPTED_S = 10
GONE_S = 5

HANG = textwrap.dedent("""\
    import os, subprocess, sys, time
    pids = sys.argv[1]
    child = subprocess.Popen(["sleep", "200"], start_new_session=True)  # a grandchild in its own session
    with open(pids + ".tmp", "w") as f:
        f.write(f"{os.getppid()} {os.getpid()} {child.pid}")
    os.replace(pids + ".tmp", pids)
    time.sleep(200)
""")


def alive(pid: int) -> bool:
    """pid is a process that has not ended (a zombie has)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def start_hanging_run(tmp_path: Path) -> tuple[subprocess.Popen, list[int]]:
    """`tolerance run` of a campaign whose truth hangs; (the run, the pids of the model's watchdog,
    the command and its grandchild) once the model is running."""
    (tmp_path / "hang.py").write_text(HANG)
    pids = tmp_path / "pids"
    external = {"command": ["{python}", "hang.py", str(pids)], "returns": "outcomes", "timeout_s": 600, "chunk_size": 8}
    campaign = {**BASE, "samples": 4096, "chunk_size": 4096, "tables": [],
                "models": {"screen": "analytical", "truth": "external", "truth_samples": 8, "external": external}}  # fmt: skip
    (tmp_path / "campaign.yaml").write_text(yaml.safe_dump(campaign))
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    # SIGINT's default restored in the run: a suite started in the background by a shell without
    # job control inherits it ignored, and the run would then never see the Ctrl-C sent to it
    run = subprocess.Popen([sys.executable, "-m", "tolerance.cli", "run", str(tmp_path / "campaign.yaml"), "--out",
                            str(tmp_path / "run")], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                           preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # fmt: skip
    deadline = time.monotonic() + STARTED_S
    while not pids.exists():
        if run.poll() is not None or time.monotonic() > deadline:
            run.kill()
            pytest.fail(f"the model never started: {run.stderr.read().decode()[-2000:]}")
        time.sleep(0.2)
    found = [int(p) for p in pids.read_text().split()]
    assert all(alive(p) for p in found)
    return run, found


def test_ctrl_c_of_the_run_ends_the_model_and_its_grandchild(tmp_path):
    run, pids = start_hanging_run(tmp_path)
    t0 = time.monotonic()
    run.send_signal(signal.SIGINT)
    code = run.wait(timeout=60)
    elapsed = time.monotonic() - t0
    assert code == 130 and elapsed < INTERRUPTED_S, (code, elapsed, run.stderr.read().decode()[-2000:])
    time.sleep(GONE_S)
    assert [p for p in pids if alive(p)] == []


def test_kill_9_of_the_run_ends_the_model_and_its_grandchild(tmp_path):
    run, pids = start_hanging_run(tmp_path)
    run.kill()
    run.wait()
    time.sleep(GONE_S)
    assert [p for p in pids if alive(p)] == []


def test_ctrl_c_as_a_watchdog_starts_ends_it_too(tmp_path, monkeypatch):
    """Ctrl-C reaching the run between a chunk's start of its watchdog and the watchdog's
    registration (a race that a loaded machine can hit): the run still ends the command at once,
    not at its timeout. The signal is sent to the run's main thread from inside Popen, and Popen
    returns only after the run has stopped every registered watchdog."""
    model = hanging_model(tmp_path, HANG, timeout_s=4.0 * INTERRUPTED_S, returns="outcomes")
    real_popen = subprocess.Popen

    def popen_then_ctrl_c(*args, **kwargs):
        proc = real_popen(*args, **kwargs)
        signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)
        time.sleep(1.0)  # the run's stop_commands is done by now
        return proc

    monkeypatch.setattr(external_model.subprocess, "Popen", popen_then_ctrl_c)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)  # Python's own, even if inherited ignored
    t0 = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            model.outcomes(make_batch(load(VehicleConfig, REFERENCE), n=2))
    finally:
        signal.signal(signal.SIGINT, previous)
    assert time.monotonic() - t0 < INTERRUPTED_S
    time.sleep(GONE_S)
    pids = tmp_path / "pids"
    assert not pids.exists() or [p for p in map(int, pids.read_text().split()) if alive(p)] == []


def hanging_model(tmp_path: Path, script: str, **spec) -> ExternalModel:
    (tmp_path / "model.py").write_text(textwrap.dedent(script))
    return ExternalModel(ExternalModelSpec(command=["{python}", "model.py", str(tmp_path / "pids")], **spec), tmp_path)


def test_the_timeout_ends_the_grandchild_too(tmp_path):
    model = hanging_model(tmp_path, HANG, timeout_s=1.0, returns="outcomes")
    t0 = time.monotonic()
    with pytest.raises(SpecError, match="longer than timeout_s = 1 s"):
        model.outcomes(make_batch(load(VehicleConfig, REFERENCE), n=2))
    assert time.monotonic() - t0 < 1.0 + INTERRUPTED_S
    assert [p for p in map(int, (tmp_path / "pids").read_text().split()) if alive(p)] == []


def test_a_file_beyond_max_output_mb_ends_the_command(tmp_path):
    """2 MiB into its output against max_output_mb = 1, and 20 MB on stdout (discarded, not held)."""
    model = hanging_model(tmp_path, """\
        import sys
        sys.stdout.write("x" * 20_000_000)
        with open(sys.argv[-1], "w") as f:
            f.write("x" * 2**21)
    """, max_output_mb=1.0, returns="outcomes")  # fmt: skip
    with pytest.raises(SpecError, match="larger than max_output_mb = 1"):
        model.outcomes(make_batch(load(VehicleConfig, REFERENCE), {"asymmetry.cn0": np.array([1e-4, 2e-4])}))
