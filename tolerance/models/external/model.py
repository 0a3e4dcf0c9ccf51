"""A user's simulation as a RollModel: the vehicles written to files of the external-model
protocol (tolerance.models.external.protocol), the command run on them in chunks (in parallel,
with a timeout), its histories judged by our rule (tolerance.models.recorded) or its figures
classified. Any failure stops the run with a SpecError that names each failed sample, before
anything is computed from the rest."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from tolerance.models import sixdof
from tolerance.models.batch import Batch, flight_conditions
from tolerance.models.declared import EVERY_FIELD
from tolerance.models.external.protocol import OUTCOME_FIGURES, read_output, write_input
from tolerance.models.outcome import outcome_table
from tolerance.models.recorded import critical_rate, observe_history, result
from tolerance.physics.observe import RollResult
from tolerance.physics.trajectory import FlightConditions
from tolerance.specs.external import EXTERNAL_MODEL, ExternalModelSpec
from tolerance.specs.loading import SpecError, load

ENV_VARIABLE = "TOLERANCE_EXTERNAL_MODEL"  # the external-model file for `--model external`
SHOWN_FAILURES = 5
HISTORY_COLUMNS = ("t_s", "h_ft", "v_ft_s", "mach", "q_psf", "p_rad_s", "p_cr_rad_s", "lambda",
                   "alpha_t_rad", "beta_t_rad", "g_n")  # fmt: skip


def _argv(command: list[str], input_path: Path, output_path: Path) -> list[str]:
    """The command with its placeholders filled in; the two paths appended when it names neither."""
    given = {"{input}": str(input_path), "{output}": str(output_path), "{python}": sys.executable}
    argv = []
    for arg in command:
        for placeholder, value in given.items():
            arg = arg.replace(placeholder, value)
        argv.append(arg)
    named = any("{input}" in a or "{output}" in a for a in command)
    return argv if named else [*argv, str(input_path), str(output_path)]


SUPERVISOR = Path(__file__).with_name("supervisor.py")
GRACE_S = 30.0  # beyond timeout_s, for the watchdog to end the command's processes
STDERR_TAIL = 4096  # bytes of the command's stderr shown in a failure
_LIVE: set[subprocess.Popen] = set()  # the watchdogs running now
_LIVE_LOCK = threading.Lock()


def stop_commands(stopping: threading.Event) -> None:
    """SIGTERM to every running watchdog: each kills its command's processes and ends. `stopping`
    is set under the same lock, so that a watchdog registered after this (its chunk started it
    just as the run was stopped) sees it and is stopped when it registers (_chunk)."""
    with _LIVE_LOCK:
        stopping.set()
        for proc in _LIVE:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)


def _end_of(path: Path) -> str:
    """The last STDERR_TAIL bytes of a file, as text ('' if there is none)."""
    try:
        with open(path, "rb") as f:
            f.seek(max(0, f.seek(0, os.SEEK_END) - STDERR_TAIL))
            return f.read().decode(errors="replace")
    except OSError:
        return ""


def _tail(text: str, lines: int = 3) -> str:
    shown = " | ".join(line.strip() for line in text.strip().splitlines()[-lines:])
    return f": {shown}" if shown else ""


@dataclass(frozen=True)
class ExternalModel:
    """The simulation `spec` describes, run in `folder` (where its relative paths resolve)."""

    spec: ExternalModelSpec
    folder: Path
    name: str = EXTERNAL_MODEL
    bench_size: int = 4
    bench_unit: str = "runs"
    own_workers: bool = True  # its chunks run at once (spec.jobs): a campaign calls it in its own process

    @property
    def label(self) -> str:
        return self.spec.label

    @property
    def cost(self) -> float:
        return self.spec.cost

    @property
    def represents(self) -> tuple[str, ...]:
        return EVERY_FIELD if self.spec.represents is None else tuple(self.spec.represents)

    def _chunk(self, batch: Batch, rows: np.ndarray, ids: np.ndarray, work: Path,
               stopping: threading.Event) -> tuple[dict, dict]:
        """Run the command on one chunk under its watchdog (supervisor.py): (checked rows by id,
        failures by id); stopped at once if the run is stopping (stop_commands)."""
        work.mkdir()
        inp, out, status, err = (work / name for name in ("input.jsonl", "output.jsonl", "status.json", "stderr.txt"))
        write_input(inp, batch, rows, ids, self.spec.returns)
        argv = _argv(self.spec.command, inp, out)
        limit = int(self.spec.max_output_mb * 2**20)
        watchdog = [sys.executable, "-I", "-S", str(SUPERVISOR), str(status), str(limit), repr(self.spec.timeout_s),
                    str(os.getpid()), str(err), "--", *argv]  # fmt: skip
        proc = subprocess.Popen(watchdog, cwd=self.folder, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)  # fmt: skip
        with _LIVE_LOCK:
            _LIVE.add(proc)
            if stopping.is_set():  # the run was stopped between the start and here: stop_commands has passed
                proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=self.spec.timeout_s + GRACE_S)
        except subprocess.TimeoutExpired:  # the watchdog itself hung: not expected
            proc.kill()
            proc.wait()
        finally:
            with _LIVE_LOCK:
                _LIVE.discard(proc)
        return self._outcome_of(status, err, out, ids, limit)

    def _outcome_of(self, status: Path, err: Path, out: Path, ids: np.ndarray, limit: int) -> tuple[dict, dict]:
        try:
            ended = json.loads(status.read_text())
        except (OSError, ValueError):
            ended = {"ended": "stopped"}
        why = None
        if ended.get("ended") != "exit" or ended.get("code") != 0:
            full = [p.name for p in (out, err) if p.is_file() and p.stat().st_size >= limit]
            if full:  # a write past RLIMIT_FSIZE: SIGXFSZ, or EFBIG where the command ignores it (Python does)
                ended = {"ended": "signal", "signal": signal.SIGXFSZ}
        if ended.get("ended") == "timeout":
            why = f"the command ran longer than timeout_s = {self.spec.timeout_s:g} s"
        elif ended.get("ended") == "stopped":
            why = "the command was stopped (the run was interrupted)"
        elif ended.get("ended") == "signal" and ended.get("signal") == signal.SIGXFSZ:
            why = f"the command wrote a file larger than max_output_mb = {self.spec.max_output_mb:g}"
        elif ended.get("ended") == "signal":
            why = f"the command was killed by signal {ended.get('signal')}{_tail(_end_of(err))}"
        elif ended.get("code") != 0:
            why = f"the command exited with status {ended.get('code')}{_tail(_end_of(err))}"
        if why is not None:
            return {}, dict.fromkeys(ids.tolist(), why)
        if out.is_file() and out.stat().st_size > limit:
            return {}, dict.fromkeys(ids.tolist(), f"its output is larger than max_output_mb = {self.spec.max_output_mb:g}")
        return read_output(out, ids, self.spec.returns)

    def rows(self, batch: Batch, ids: np.ndarray | None = None) -> list[dict]:
        """The checked output row of every vehicle of the batch, in its order; `ids` name them
        in the files (default 0..n-1). Raises SpecError when any sample failed."""
        ids = np.arange(batch.n) if ids is None else np.asarray(ids, dtype=np.int64)
        if np.unique(ids).size != ids.size:
            raise SpecError("external model: the sample ids of a run must be distinct")
        chunks = [np.arange(batch.n)[k : k + self.spec.chunk_size] for k in range(0, batch.n, self.spec.chunk_size)]
        stopping = threading.Event()
        with tempfile.TemporaryDirectory(prefix="tolerance-external-") as tmp, ThreadPoolExecutor(self.spec.jobs) as pool:
            work = [pool.submit(self._chunk, batch, part, ids[part], Path(tmp, f"chunk-{k}"), stopping)
                    for k, part in enumerate(chunks)]  # fmt: skip
            try:
                done = [w.result() for w in work]
            except BaseException:  # Ctrl-C, SIGTERM: every command's watchdog ends it, then the run unwinds
                for w in work:
                    w.cancel()
                stop_commands(stopping)
                raise
        got = {i: row for checked, _ in done for i, row in checked.items()}
        failed = {i: why for _, fails in done for i, why in fails.items()}
        if failed:
            shown = "; ".join(f"sample {i}: {failed[i]}" for i in sorted(failed)[:SHOWN_FAILURES])
            more = f" (and {len(failed) - SHOWN_FAILURES} more)" if len(failed) > SHOWN_FAILURES else ""
            raise SpecError(
                f"external model `{' '.join(self.spec.command)[:80]}` failed for {len(failed)} of {batch.n} samples, so no "
                f"result was made from the rest: {shown}{more}. Fix the model or its wrapper (docs/external-models.md) and run again"
            )
        return [got[int(i)] for i in ids]

    def run(self, batch: Batch, flight: FlightConditions | None = None, ids: np.ndarray | None = None) -> RollResult:
        """Figures of every vehicle of the batch."""
        return self._judge(batch, self.rows(batch, ids), flight)

    def _judge(self, batch: Batch, rows: list[dict], flight: FlightConditions | None) -> RollResult:
        """The figures of checked output rows: as given (returns: outcomes), or folded from the
        histories, max q at the model's t_max_q_s or by the point-mass rule (as the 6-DOF's)."""
        if self.spec.returns == "outcomes":
            figures = {k: np.array([r[k] for r in rows], dtype=bool if k == "sign_change" else float) for k in OUTCOME_FIGURES}
            return RollResult(step_s=np.nan, p_history=None, **figures)
        steps = np.array([r["t_s"][1] for r in rows])
        if any("t_max_q_s" not in r for r in rows):
            flight = flight_conditions(batch) if flight is None else flight
            by_step = {dt: sixdof.max_q_steps(batch, flight, dt) for dt in np.unique(steps)}
        obs, max_q = [], []
        for v, (r, dt) in enumerate(zip(rows, steps)):
            one = batch.take(np.array([v]))
            if "p_cr_rad_s" not in r:
                r["p_cr_rad_s"] = critical_rate(one, r["q_psf"], r["cma_per_rad"])
            step = int(np.rint(r["t_max_q_s"] / dt)) if "t_max_q_s" in r else by_step[dt][v]
            figures, taken = observe_history(one, r["p_rad_s"], r["p_cr_rad_s"], r["g_n"], step)
            obs.append(figures)
            max_q.append(taken)
        return result(obs, steps, max_q)

    def outcomes(self, batch: Batch, flight: FlightConditions | None = None, ids: np.ndarray | None = None) -> pd.DataFrame:
        return outcome_table(batch, self.run(batch, flight, ids))

    def simulate(self, batch: Batch, index: int = 0) -> tuple[pd.DataFrame, pd.Series]:
        """History (the columns the model returned, the rest NaN; no rows for returns: outcomes)
        and outcome row of one vehicle."""
        one = batch.take(np.array([index]))
        rows = self.rows(one)
        outcome = outcome_table(one, self._judge(one, rows, None)).iloc[0]
        if self.spec.returns == "outcomes":
            return pd.DataFrame(columns=list(HISTORY_COLUMNS), dtype=float), outcome
        r = rows[0]
        n = r["t_s"].size
        r["lambda"] = r["p_rad_s"] / r["p_cr_rad_s"]
        return pd.DataFrame({c: r.get(c, np.full(n, np.nan)) for c in HISTORY_COLUMNS}), outcome


def from_spec(spec: ExternalModelSpec, named_in: Path) -> ExternalModel:
    """The external model `spec` describes, given in a file of folder `named_in` (its `folder` relative to it)."""
    located = spec.located(named_in)
    return ExternalModel(located, Path(located.folder))


def from_file(path: str | Path) -> ExternalModel:
    """The external model of a YAML file (tolerance.specs.external)."""
    return from_spec(load(ExternalModelSpec, path), Path(path).parent)


def from_environment() -> ExternalModel:
    path = os.environ.get(ENV_VARIABLE, "").strip()
    if not path:
        raise SpecError(
            f"model `external` runs your own simulation and needs its description: set {ENV_VARIABLE} to an "
            "external-model file (command, returns, timeout_s, chunk_size; see docs/external-models.md)"
        )
    return from_file(path)
