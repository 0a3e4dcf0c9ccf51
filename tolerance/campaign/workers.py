"""Worker processes end with the run that started them.

joblib's loky workers outlive their parent: they wait for work for minutes after it is killed
(kill -9 leaves no chance to stop them), and one in the middle of a chunk finishes it. So every
worker of a run's pool starts, before its first task (the pool's initializer, `loky_config`), a
thread that ends the process once the run that created it is gone; and the CLI, on SIGTERM or
Ctrl-C, stops the pool before it exits (shutdown_workers). Dask workers have their nanny.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import threading
import time

from joblib import parallel_config

POLL_S = 0.2  # how often a worker looks at its parent
EXIT_ORPHANED = 70  # a worker's exit status when its run is gone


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
    """joblib's loky backend with workers that end with the run."""
    return parallel_config(backend="loky", initializer=end_with_parent)


def shutdown_workers() -> None:
    """Kill the workers of joblib's loky pool, if this process has one."""
    if "joblib.externals.loky.reusable_executor" not in sys.modules:
        return
    from joblib.externals.loky import reusable_executor

    executor = getattr(reusable_executor, "_executor", None)
    if executor is not None:
        executor.shutdown(wait=False, kill_workers=True)
