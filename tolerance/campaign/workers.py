"""A run's calls on this machine: this process and a loky pool of workers that end with the run.

`here_and_on_workers` runs a list of calls (a chunk, a truth piece) `jobs` at a time: this
process takes them one after another while jobs - 1 workers take the others, each the next
call as soon as it is free. This process's share saves one worker's start, its imports
(scipy.stats, pandas, numba, the models: about 2 s of CPU) and its kernels' loading, and uses
the kernels the run's warm-up loaded. `tolerance run --jobs N` (not --resume) starts the pool
(start_pool) once the campaign is read and checked, while this process imports the run's
modules and warms up; the first calls find it started.

loky's workers outlive their parent: they wait for work for minutes after it is killed (kill -9
leaves no chance to stop them), and one in the middle of a chunk finishes it. So every worker
starts, before its first task (the pool's initializer), a thread that ends the process once
the run that created it is gone (end_with_parent); and the CLI, on SIGTERM or Ctrl-C, stops the
pool before it exits (shutdown_workers). Dask workers have their nanny.
"""

from __future__ import annotations

import importlib
import multiprocessing
import os
import queue
import threading
import time
from collections.abc import Callable, Iterator, Sequence

from joblib.externals.loky import ProcessPoolExecutor

POLL_S = 0.2  # how often a worker looks at its parent
EXIT_ORPHANED = 70  # a worker's exit status when its run is gone
IDLE_S = 300  # how long an idle worker waits for the run's next calls (joblib's default)
_starting: list[threading.Thread] = []  # start_pool's thread, until the run's first calls
_pools: list[tuple[int, ProcessPoolExecutor]] = []  # the run's pool and its size, once started (its own, not joblib's)

Call = tuple[Callable, tuple]  # a function and its arguments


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


def _pool(workers: int) -> ProcessPoolExecutor:
    """A pool of at least `workers` workers that end with the run: the one started before, if it
    has as many and works (here_and_on_workers gives it no more calls at a time than it asks
    for), else a new one. A loky pool of the tool's own, apart from joblib's reusable one, which
    a model's own workers use (JSBSim's processes)."""
    if _pools and _pools[0][0] >= workers and not _pools[0][1]._flags.broken:  # broken: a worker was killed
        return _pools[0][1]
    _stop_pools()
    _pools.append((workers, ProcessPoolExecutor(max_workers=workers, timeout=IDLE_S, initializer=end_with_parent)))
    return _pools[0][1]


def start_pool(workers: int, module: str) -> None:
    """Start, in the background, the pool of `workers` workers that here_and_on_workers(jobs =
    workers + 1) uses, each worker importing `module` (what a call runs on) first. Whatever goes
    wrong here is left to the run's own calls, which start the pool again and say what failed."""

    def start() -> None:
        try:
            pool = _pool(workers)
            for _ in range(workers):
                pool.submit(_import, module)  # its error, if any, is the run's own calls' to say
        except Exception:  # noqa: BLE001 - said, if it lasts, by the run's own calls
            pass

    thread = threading.Thread(target=start, name="tolerance-start-pool", daemon=True)
    thread.start()
    _starting.append(thread)


def _import(module: str) -> None:
    """In a worker: import `module` (None back: a module does not pickle)."""
    importlib.import_module(module)


class _Calls:
    """The calls not yet taken, taken one at a time by this process and by the pool's callbacks,
    and how many the pool took."""

    def __init__(self, calls: Sequence[Call]) -> None:
        self._left, self._lock, self._stopped, self.to_pool = iter(enumerate(calls)), threading.Lock(), False, 0

    def take(self, for_pool: bool) -> tuple[int, Call] | None:
        with self._lock:
            item = None if self._stopped else next(self._left, None)
            self.to_pool += item is not None and for_pool
            return item

    def stop(self) -> None:
        with self._lock:
            self._stopped = True


def here_and_on_workers(calls: Sequence[Call], jobs: int) -> Iterator[tuple[int, object]]:
    """(index, result) of each call as it finishes, `jobs` at a time: here, one after another,
    and on a pool of jobs - 1 workers (none for a single call: it runs here). A call's error is
    raised here (a worker's once this process's call in hand is over) and the pool then stopped,
    its calls in flight with it."""
    while _starting:
        _starting.pop().join()
    left, finished = _Calls(calls), queue.SimpleQueue()
    pool = _pool(jobs - 1) if len(calls) > 1 else None

    def give() -> None:  # the next call to the pool, when one is left
        item = left.take(for_pool=True)
        if item is not None:
            index, (function, args) = item
            pool.submit(function, *args).add_done_callback(lambda future: done(index, future))

    def done(index: int, future) -> None:  # in the pool's thread
        finished.put((index, future))
        try:
            give()
        except BaseException as exc:  # noqa: BLE001 - a pool that broke: raised where the results are read
            finished.put((None, exc))

    def result(item) -> tuple[int, object]:
        index, outcome = item
        if index is None:
            raise outcome
        return index, outcome.result()

    received = 0
    try:
        for _ in range(min(jobs - 1, len(calls) - 1)):  # one call at least is this process's
            give()
        while (item := left.take(for_pool=False)) is not None:
            index, (function, args) = item
            yield index, function(*args)
            while not finished.empty():
                received += 1
                yield result(finished.get())
        while received < left.to_pool:  # every call taken: the pool's last ones
            received += 1
            yield result(finished.get())
    except BaseException:
        left.stop()
        _stop_pools()
        raise


def _stop_pools() -> None:
    while _pools:
        _pools.pop()[1].shutdown(wait=False, kill_workers=True)


def shutdown_workers() -> None:
    """Kill the workers of the run's pool (once start_pool's start is over) and of joblib's (a
    model's own workers), if any."""
    while _starting:
        _starting.pop().join()
    _stop_pools()
    from joblib.externals.loky import reusable_executor

    executor = getattr(reusable_executor, "_executor", None)
    if executor is not None:
        executor.shutdown(wait=False, kill_workers=True)
