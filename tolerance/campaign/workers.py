"""Worker processes end with the run that started them.

joblib's loky workers outlive their parent: they wait for work for minutes after it is killed
(kill -9 leaves no chance to stop them), and one in the middle of a chunk finishes it. So every
worker of a run's pool starts, before its first task (the pool's initializer, `loky_config`), a
thread that ends the process once the run that created it is gone; and the CLI, on SIGTERM or
Ctrl-C, stops the pool before it exits (shutdown_workers). Dask workers have their nanny.

A worker's start is its imports (scipy.stats, pandas, numba, the models: about 2 s of CPU), so
`tolerance run --jobs N` (not --resume) starts its pool (start_pool) once the campaign is read
and checked, while this process imports the run's modules and warms up its kernels; the run's
first parallel call waits for that start and reuses the pool.
"""

from __future__ import annotations

import importlib
import multiprocessing
import os
import sys
import threading
import time

from joblib import Parallel, delayed, parallel_config

POLL_S = 0.2  # how often a worker looks at its parent
EXIT_ORPHANED = 70  # a worker's exit status when its run is gone
_starting: list[threading.Thread] = []  # start_pool's thread, until a run's first parallel call


def end_with_parent() -> None:
    """In a new worker: start the thread that ends this process when the run is gone.

    The run is the process that created this worker (its pid travels with the worker), not the
    current parent: a worker that starts after the run was killed has been re-parented already.
    The models' kernels release the interpreter (physics.block_kernels), so a worker ends within
    POLL_S, in the middle of a kernel too."""
    run = multiprocessing.parent_process().pid

    def watch() -> None:
        while os.getppid() == run:
            time.sleep(POLL_S)
        os._exit(EXIT_ORPHANED)

    threading.Thread(target=watch, name="end-with-parent", daemon=True).start()


def loky_config() -> parallel_config:
    """joblib's loky backend with workers that end with the run (once start_pool's start is over:
    one parallel call at a time)."""
    while _starting:
        _starting.pop().join()
    return _pool_config()


def _pool_config() -> parallel_config:
    return parallel_config(backend="loky", initializer=end_with_parent)


def start_pool(jobs: int, module: str) -> None:
    """Start, in the background, the loky pool of `jobs` workers that loky_config's calls with
    n_jobs=jobs reuse, each worker importing `module` (what a chunk runs on) meanwhile. Whatever
    goes wrong here is left to the run's own call, which starts the pool again and says what
    failed."""

    def start() -> None:
        try:
            with _pool_config():
                Parallel(n_jobs=jobs)(delayed(_import)(module) for _ in range(jobs))
        except Exception:  # noqa: BLE001 - said, if it lasts, by the run's own call
            pass

    thread = threading.Thread(target=start, name="tolerance-start-pool", daemon=True)
    thread.start()
    _starting.append(thread)


def _import(module: str) -> None:
    """In a worker: import `module` (None back: a module does not pickle)."""
    importlib.import_module(module)


def shutdown_workers() -> None:
    """Kill the workers of joblib's loky pool, if this process has one."""
    if "joblib.externals.loky.reusable_executor" not in sys.modules:
        return
    from joblib.externals.loky import reusable_executor

    executor = getattr(reusable_executor, "_executor", None)
    if executor is not None:
        executor.shutdown(wait=False, kill_workers=True)
