"""run_blocks hands every block to exactly one call, in ranges that tile them, whatever the
number of blocks and threads (that a vehicle's figures do not depend on its block or the
threads is tested with each model: test_roll, test_sixdof)."""

import numba
import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tolerance.models import get_model
from tolerance.models.batch import make_batch, mostly_distinct
from tolerance.physics import block_kernels
from tolerance.physics.block_kernels import block_kernel, run_blocks

from ..conftest import numba_threads


@block_kernel
def _count(first, stop, seen, calls):
    """seen[b] += 1 for every block b of the call; calls[first] = stop, the call's range."""
    for b in range(first, stop):
        seen[b] += 1.0
    calls[first] = stop


@given(n_blocks=st.integers(0, 300), threads=st.integers(1, numba.config.NUMBA_NUM_THREADS))
@settings(max_examples=60, deadline=None)
def test_every_block_is_flown_once_in_ranges_that_tile_them(n_blocks, threads):
    seen, calls = np.zeros(n_blocks), np.full(n_blocks + 1, -1)
    with numba_threads(threads):
        run_blocks(_count, n_blocks, seen, calls)
    np.testing.assert_array_equal(seen, np.ones(n_blocks))
    starts = np.flatnonzero(calls[:n_blocks] >= 0)
    if n_blocks:  # the calls' ranges follow one another from 0 to n_blocks
        np.testing.assert_array_equal(calls[starts], np.append(starts[1:], n_blocks))
        assert starts[0] == 0
        pieces = min(n_blocks, block_kernels.PIECES_PER_THREAD * threads) if threads > 1 else 1
        assert starts.size == pieces


@pytest.mark.parametrize("model", ["analytical", "linear"])
@pytest.mark.parametrize("own_trajectories", [False, True])
def test_a_models_outcomes_do_not_depend_on_the_number_of_threads(reference, model, own_trajectories):
    """Outcome tables to the bit on one thread and on all, on a shared trajectory (the stored
    kernels) and with every vehicle its own mass (the fused ones), in many blocks."""
    rng = np.random.default_rng(3)
    n = 600
    columns = {"asymmetry.cn0": rng.normal(0.0, 3e-4, n), "asymmetry.cm0": rng.normal(0.0, 3e-4, n),
               "entry.roll_rate_rad_s": rng.uniform(5.0, 20.0, n)}  # fmt: skip
    if own_trajectories:
        columns["mass.mass_slug"] = reference.mass.mass_slug * rng.uniform(0.97, 1.03, n)
    batch = make_batch(reference, columns)
    assert mostly_distinct(batch) == own_trajectories
    flown = get_model(model)
    together = flown.outcomes(batch)
    with numba_threads(1):
        alone = flown.outcomes(batch)
    pd.testing.assert_frame_equal(together, alone)
