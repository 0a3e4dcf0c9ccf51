"""Where a run's chunks and truth runs go: this process and loky workers on this machine
(tolerance.campaign.workers), or a Dask cluster (`--backend dask --scheduler ADDRESS`, through
joblib), checked before any work starts."""

from __future__ import annotations

import logging
import re
from collections.abc import Iterator, Sequence
from contextlib import nullcontext

from joblib import Parallel, delayed, parallel_config

from tolerance.campaign.workers import Call, here_and_on_workers
from tolerance.specs.loading import SpecError

DASK_WAIT_S = 10  # for the scheduler to answer, and for its first worker


# A Dask scheduler's address: [protocol://]host:port, the host a name, an IPv4 or a bracketed IPv6 address.
SCHEDULER = re.compile(r"(?:(?:tcp|tls|ws|wss|ucx)://)?(?:[A-Za-z0-9](?:[A-Za-z0-9.-]*[A-Za-z0-9])?|\[[0-9A-Fa-f:.]+\]):(\d{1,5})")


def check_scheduler(backend: str, scheduler: str | None) -> None:
    """SpecError unless --backend dask has a --scheduler address Dask can connect to."""
    if backend != "dask":
        return
    if not scheduler:
        raise SpecError("--backend dask needs --scheduler ADDRESS (e.g. tcp://127.0.0.1:8786)")
    match = SCHEDULER.fullmatch(scheduler)
    if match is None or not 0 < int(match[1]) < 65536:
        raise SpecError(f"--scheduler {scheduler[:200]!r} is not a scheduler address: give [tcp://]HOST:PORT, e.g. "
                        "tcp://127.0.0.1:8786 (an IPv6 host in brackets, [::1]:8786)")  # fmt: skip


def backend_config(backend: str, scheduler: str | None):
    """(the Dask client or None, the configuration run_calls runs under: joblib's for Dask,
    nothing for loky) of `--backend`; SpecError, naming what to do, for a scheduler that cannot
    be reached or has no workers."""
    if backend == "dask":
        check_scheduler(backend, scheduler)
        try:
            from dask.distributed import Client
        except ImportError:
            raise SpecError("--backend dask needs dask.distributed: pip install 'tolerance[dask]'") from None
        # A lost scheduler is reported once, by the CLI, not also as the tracebacks the client and
        # its event loop log.
        for name in ("distributed.client", "tornado.application"):
            logging.getLogger(name).setLevel(logging.CRITICAL)
        try:
            client = Client(scheduler, timeout=f"{DASK_WAIT_S}s")
        except (OSError, ValueError) as exc:
            raise SpecError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        try:
            client.wait_for_workers(1, timeout=DASK_WAIT_S)
        except TimeoutError:
            client.close()
            raise SpecError(
                f"--scheduler {scheduler} has no workers (waited {DASK_WAIT_S} s): start some (`dask worker "
                f"{scheduler}`), then run again with --resume"
            ) from None
        return client, parallel_config(backend="dask")
    if backend != "loky":
        raise SpecError(f"--backend must be loky or dask, got {backend!r}")
    return None, nullcontext()


def run_calls(calls: Sequence[Call], jobs: int, backend: str) -> Iterator[tuple[int, object]]:
    """(index, result) of each call (function, arguments) as it finishes: all here, one after
    another, when jobs is 1; else here and on jobs - 1 loky workers, or on the Dask cluster of
    backend_config's configuration (which the caller holds)."""
    if jobs == 1:
        return ((index, function(*args)) for index, (function, args) in enumerate(calls))
    if backend == "loky":
        return here_and_on_workers(calls, jobs)
    return Parallel(n_jobs=-1, return_as="generator_unordered")(delayed(_indexed)(i, call) for i, call in enumerate(calls))


def _indexed(index: int, call: Call) -> tuple[int, object]:
    function, args = call
    return index, function(*args)
