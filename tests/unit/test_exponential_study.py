"""The exponential (Magnus-4) step of scripts/exponential_study.py, the study behind "An
exponential scheme, studied" (docs/linear-model.md): its elementary functions against numpy's,
and its roll figures against the model's converged RK4."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))

import exponential_study as study  # noqa: E402

from tolerance.models import evaluator  # noqa: E402
from tolerance.models.batch import make_batch  # noqa: E402


@njit
def _elementary(t, x):
    s, c = study._sincos(t)
    return s, c, study._exp(x)


@settings(max_examples=300, deadline=None)
@given(st.floats(-200.0, 200.0), st.floats(-4.0, 4.0))
def test_sine_cosine_and_exponential_match_numpy(t, x):
    s, c, e = _elementary(t, x)
    assert abs(s - np.sin(t)) < 1e-14 and abs(c - np.cos(t)) < 1e-14
    assert abs(e / np.exp(x) - 1.0) < 1e-11


def test_the_step_follows_a_converged_rk4():
    """p at max q and the peak load factor of three trims (a roll-up below, near and above the
    critical values), the scheme at 50 ms against the model at 3.125 ms. The bar on p (1.5e-6,
    the scheme is within 5e-7) is missed by the exponential midpoint (up to 1.6e-5) and with Eq.
    L12's s held at the step's start (up to 3.8e-6); the load factor's peak is sampled at the
    steps (1.9e-3 at the entry's nutation)."""
    moments = {"asymmetry.cn0": np.array([1e-4, 6e-4, 0.0]), "asymmetry.cm0": np.array([0.0, 0.0, -1e-3])}
    ours = study.evaluate_at(0.05)(make_batch(study._config([], 0.05), moments))
    batch = make_batch(study._config([], 0.003125), moments)
    model = evaluator("linear", batch.config)(batch)
    np.testing.assert_allclose(ours["p_max_q_rad_s"], model["p_max_q_rad_s"], rtol=1.5e-6)
    np.testing.assert_allclose(ours["max_load_factor_g"], model["max_load_factor_g"], rtol=3e-3)
    assert list(ours["roll_class"]) == list(model["roll_class"])
