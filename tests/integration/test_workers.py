"""A run's calls go to this process and to its pool (tolerance.campaign.workers): each call
once, its result back with its index; the pool started before the run needs it (start_pool)
is the pool the calls use; a call's error is raised and the pool stopped. And the sample table
written while the caller computes from it (tolerance.campaign.store.concatenated_chunks) is the
chunks' table, or no file."""

from __future__ import annotations

import os
import sys
import time

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tolerance.campaign import store, workers
from tolerance.campaign.workers import here_and_on_workers, shutdown_workers, start_pool
from tolerance.specs.loading import SpecError

PROBED = "tolerance.campaign.tables"  # a module this file does not import: in a worker only if start_pool imported it


def _probe(i: int, seconds: float = 0.0) -> tuple[int, int, bool]:
    time.sleep(seconds)
    return i, os.getpid(), PROBED in sys.modules


def _fail(i: int) -> None:
    raise ValueError(f"call {i} failed")


def _mark(i: int, folder: str) -> None:
    """A call that writes when it started and ended (time.time, the same clock in every process)."""
    start = time.time()
    time.sleep(0.1)
    with open(os.path.join(folder, f"{i}.start"), "w") as f:
        f.write(f"start {start}")
    with open(os.path.join(folder, f"{i}.end"), "w") as f:
        f.write(f"end {time.time()}")


def _refuse(i: int) -> None:
    raise SpecError(f"call {i}: 3 of its vehicles have outcomes that are not finite")


def test_the_started_pool_is_the_runs_pool_with_its_imports_done():
    shutdown_workers()  # no pool of an earlier test
    start_pool(2, PROBED)
    got = list(here_and_on_workers([(_probe, (i, 0.05)) for i in range(24)], 3))
    started = set(workers._pools[0][1]._processes)
    assert sorted(index for index, _ in got) == list(range(24)) and all(index == i for index, (i, _, _) in got)
    places = {pid for _, (_, pid, _) in got}
    assert len(started) == 2 and os.getpid() in places and places - {os.getpid()} <= started
    assert all(imported for _, (_, pid, imported) in got if pid != os.getpid())
    shutdown_workers()


def test_fewer_calls_at_a_time_reuse_the_pool_and_no_more_run_at_once(tmp_path):
    """The truth's few pieces after the chunks (jobs 2 of a pool of 3 workers): the same pool, and
    never more than `jobs` calls at a time (each call marks its start and end in a file)."""
    shutdown_workers()
    start_pool(3, PROBED)
    list(here_and_on_workers([(_probe, (i,)) for i in range(4)], 4))
    pool = workers._pools[0][1]
    got = list(here_and_on_workers([(_mark, (i, str(tmp_path))) for i in range(8)], 2))
    assert workers._pools[0][1] is pool and sorted(index for index, _ in got) == list(range(8))
    events = sorted(float(t) * (1 if kind == "start" else -1) for name in os.listdir(tmp_path)
                    for kind, t in [(tmp_path / name).read_text().split()])  # fmt: skip
    running = max(np.cumsum([1 if t > 0 else -1 for t in sorted(events, key=abs)]))
    assert running <= 2
    shutdown_workers()


def test_a_pool_that_cannot_start_leaves_the_run_its_own_calls(capfd):
    shutdown_workers()
    start_pool(2, "tolerance.no_such_module")
    got = list(here_and_on_workers([(_probe, (i,)) for i in range(6)], 3))
    assert sorted(index for index, _ in got) == list(range(6))
    assert "Traceback" not in capfd.readouterr().err
    shutdown_workers()


def test_a_workers_spec_error_comes_back_as_one_the_cli_says():
    """A chunk's refusal on a worker (its outcomes not finite) is a SpecError here, its message
    whole: the CLI says it as one paragraph, exit 2, like this process's own."""
    shutdown_workers()
    with pytest.raises(SpecError, match=r"^call 0: 3 of its vehicles have outcomes that are not finite$"):
        list(here_and_on_workers([(_refuse, (0,)), (_probe, (1, 0.3))], 2))


@settings(max_examples=12, deadline=None)
@given(st.lists(st.sampled_from([0.0, 0.01, 0.05]), max_size=10))
def test_every_call_runs_once_with_its_index_whatever_the_calls_take(seconds):
    """Calls of any number and durations, 3 at a time (one pool, reused): each result once, with
    its call's index, however the calls finish."""
    got = list(here_and_on_workers([(_probe, (i, t)) for i, t in enumerate(seconds)], 3))
    assert sorted(index for index, _ in got) == list(range(len(seconds)))
    assert all(index == i for index, (i, _, _) in got)


def test_a_single_call_runs_here_without_a_pool():
    shutdown_workers()
    assert [(index, pid) for index, (_, pid, _) in here_and_on_workers([(_probe, (0,))], 4)] == [(0, os.getpid())]
    assert not workers._pools


@pytest.mark.parametrize("failing, where", [(0, "on the worker"), (1, "here")])
def test_a_calls_error_is_raised_and_stops_the_pool(failing, where):
    """With jobs 2, the pool is given call 0 first and this process takes call 1."""
    shutdown_workers()
    calls = [(_fail, (i,)) if i == failing else (_probe, (i, 0.3)) for i in range(6)]
    with pytest.raises(ValueError, match=f"call {failing} failed"):
        list(here_and_on_workers(calls, 2))
    assert not workers._pools, f"a call's error {where} left the pool running"


def _chunks(tmp_path, sizes):
    rng = np.random.default_rng(7)
    frames, paths, start = [], [], 0
    for i, size in enumerate(sizes):
        frame = pd.DataFrame({"sample_id": np.arange(start, start + size), "x": rng.normal(size=size), "locked_in": rng.random(size) < 0.1})
        path = tmp_path / f"{i:05d}.arrow"
        store.write_chunk(frame, path, start, start + size, "digest")
        frames.append(frame)
        paths.append(path)
        start += size
    return paths, pd.concat(frames, ignore_index=True)


def test_the_sample_table_is_the_chunks_in_order(tmp_path):
    paths, expected = _chunks(tmp_path, [5, 0, 17, 3])
    out = tmp_path / store.SAMPLES
    with store.concatenated_chunks(paths, out) as samples:
        pd.testing.assert_frame_equal(samples, expected)
    pd.testing.assert_frame_equal(pd.read_parquet(out), expected)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_a_failed_write_raises_and_leaves_no_file(tmp_path):
    paths, _ = _chunks(tmp_path, [4, 4])
    out = tmp_path / "missing-folder" / store.SAMPLES
    with pytest.raises(FileNotFoundError):
        with store.concatenated_chunks(paths, out):
            pass
    assert not out.parent.exists()


def test_a_failure_of_the_caller_waits_for_the_write(tmp_path):
    paths, expected = _chunks(tmp_path, [6, 2])
    out = tmp_path / store.SAMPLES
    with pytest.raises(ZeroDivisionError):
        with store.concatenated_chunks(paths, out):
            raise ZeroDivisionError
    pd.testing.assert_frame_equal(pd.read_parquet(out), expected)  # whole: the write was over before the error went on
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
