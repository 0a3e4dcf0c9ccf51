"""observe.observe_step on its two layouts: a column of an (N_OBS, n) array (the 6-DOF, the
linear model, recorded histories) and rows a constant distance apart in a flat array (the roll
kernels' work arrays). Both must fold the same steps into the same figures, to the bit."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tolerance.physics import observe
from tolerance.physics.observe import N_OBS, new_observations, observe_step

STEPS = st.lists(
    st.tuples(st.floats(-30.0, 30.0), st.floats(0.01, 40.0), st.floats(0.0, 20.0)), min_size=1, max_size=40
)


@settings(max_examples=40, deadline=None)
@given(steps=STEPS, max_q=st.integers(0, 45), column=st.integers(0, 2), offset=st.integers(0, 5),
       distance=st.integers(3, 6), p0=st.floats(-15.0, 15.0))  # fmt: skip
def test_flat_rows_fold_steps_as_columns(steps, max_q, column, offset, distance, p0):
    """The same (p, p_cr, g_N) steps into column `column` of a 2-D array and into rows
    `distance` apart from index `offset + column` of a flat one give the same observations, and
    leave the other columns and cells untouched."""
    columns = new_observations(3)
    flat = np.full(offset + N_OBS * distance, -7.0)
    for r in range(N_OBS):
        flat[offset + r * distance : offset + r * distance + 3] = columns[r]
    before = flat.copy()
    for k, (p, pcr, gn) in enumerate(steps):
        observe_step(columns, column, k, k <= max_q, p, p0, pcr, gn, 0.9)
        observe_step(flat, (offset + column, distance), k, k <= max_q, p, p0, pcr, gn, 0.9)
    cells = offset + np.arange(N_OBS) * distance + column
    np.testing.assert_array_equal(flat[cells], columns[:, column])
    others = np.setdiff1d(np.arange(flat.size), cells)
    np.testing.assert_array_equal(flat[others], before[others])
    assert columns[observe.MAX_GN, column] == max(gn for _, _, gn in steps)
    if max_q < len(steps):  # the figures at max q are its step's, whatever comes after
        assert (columns[observe.P_MAX_Q, column], columns[observe.PCR_MAX_Q, column]) == steps[max_q][:2]
