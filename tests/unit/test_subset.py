"""Choice of the 6-DOF subset and the agreement figures."""

import numpy as np
import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st

from tolerance.campaign.subset import agreement, compare, select_subset
from tolerance.specs.campaign import SixDof


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 400), st.integers(0, 60), st.floats(0.0, 1.0), st.integers(0, 2**32 - 1))
def test_stratified_subset(n, size, fraction, seed):
    margin = np.random.default_rng(seed).uniform(0.0, 2.0, n)
    spec = SixDof(samples=size, select="stratified", random_fraction=fraction)
    rows, at_random = select_subset(margin, spec, seed)
    size = min(size, n)
    assert rows.size == size == np.unique(rows).size and np.all(np.diff(rows) > 0)
    assert at_random.sum() == round(size * fraction)
    boundary = rows[~at_random]
    others = np.setdiff1d(np.arange(n), rows)
    if boundary.size and others.size:  # the boundary picks are the nearest to margin 1 of those not drawn
        assert np.abs(margin[boundary] - 1).max() <= np.abs(margin[others] - 1).min()
    again, _ = select_subset(margin, spec, seed)
    assert np.array_equal(rows, again)


def test_random_subset_is_uniform():
    margin = np.ones(1000)
    hits = np.zeros(1000)
    for seed in range(300):
        rows, at_random = select_subset(margin, SixDof(samples=100, select="random"), seed)
        assert at_random.all()
        hits[rows] += 1
    # each row is chosen with probability 0.1: 30 of 300 on average, binomial sd 5.2
    assert 3.5 < hits.std() < 7.0


def test_compare_and_agreement():
    classes = pd.Categorical(["persistent_lockin", "transient", "breakout"])
    ana = pd.DataFrame({"roll_class": classes, "delta_p_max_q_rad_s": [1.0, 2, 3], "max_load_factor_g": [1.0, 2, 3],
                        "lockin_margin": [1.0, 0.5, 0.7]})  # fmt: skip
    six = ana.assign(roll_class=pd.Categorical(["persistent_lockin", "transient", "transient"]))
    table = compare(np.array([4, 9, 11]), np.array([True, True, False]), ana, six)
    assert table["agree"].tolist() == [True, True, False]
    assert table["selection"].tolist() == ["random", "random", "boundary"]
    assert agreement(table) == {"all": 2 / 3, "random": 1.0, "boundary": 0.0, "lockin_confirmed": 1.0}
    none_locked = compare(np.array([9, 11]), np.array([True, False]), ana.iloc[1:], six.iloc[1:])
    assert agreement(none_locked)["lockin_confirmed"] is None
