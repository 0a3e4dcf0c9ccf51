"""The run's pool, started before the run needs it (tolerance.campaign.workers.start_pool), is
the pool the run's parallel calls use; and the sample table written while the caller computes
from it (tolerance.campaign.store.concatenated_chunks) is the chunks' table, or no file."""

from __future__ import annotations

import os
import sys

import numpy as np
import pandas as pd
import pytest
from joblib import Parallel, delayed
from joblib.externals.loky import reusable_executor

from tolerance.campaign import store
from tolerance.campaign.workers import loky_config, shutdown_workers, start_pool

PROBED = "tolerance.campaign.tables"  # a module this file does not import: in a worker only if start_pool imported it


def _probe() -> tuple[int, bool]:
    return os.getpid(), PROBED in sys.modules


def test_the_started_pool_is_the_runs_pool_with_its_imports_done():
    shutdown_workers()  # no pool of an earlier test
    start_pool(2, PROBED)
    with loky_config():  # waits for the start
        started = set(reusable_executor._executor._processes)
        probed = Parallel(n_jobs=2)(delayed(_probe)() for _ in range(8))
    assert len(started) == 2 and {pid for pid, _ in probed} <= started
    assert all(imported for _, imported in probed)
    shutdown_workers()


def test_a_pool_that_cannot_start_leaves_the_run_its_own_call(capfd):
    shutdown_workers()
    start_pool(2, "tolerance.no_such_module")
    with loky_config():
        probed = Parallel(n_jobs=2)(delayed(_probe)() for _ in range(4))
    assert len(probed) == 4 and not any(imported for _, imported in probed)
    assert "Traceback" not in capfd.readouterr().err
    shutdown_workers()


def _chunks(tmp_path, sizes):
    rng = np.random.default_rng(7)
    frames, paths, start = [], [], 0
    for i, size in enumerate(sizes):
        frame = pd.DataFrame({"sample_id": np.arange(start, start + size), "x": rng.normal(size=size), "locked_in": rng.random(size) < 0.1})
        path = tmp_path / f"{i:05d}.parquet"
        store.write_parquet(frame, path)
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
