"""The kinematics of the total angle of attack (Eq. L12, tolerance.physics.incidence): the term
against the exact rate of the 6-DOF's incidence, its invariants, and the linear model's rolling
trim at a large incidence against the 6-DOF's at the same frozen conditions."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from tolerance.models import linear, sixdof
from tolerance.models.batch import earth_of, make_batch
from tolerance.physics import linear as kernel
from tolerance.physics import sixdof as six
from tolerance.physics import trim
from tolerance.physics.incidence import tangential_turn
from tolerance.physics.trajectory import FlightConditions

from .test_linear import with_linear_step
from .test_sixdof import batch_of, fly


@njit(cache=True)
def turn(d_re, d_im, w_re, w_im):
    return tangential_turn(d_re, d_im, w_re, w_im)


def incidence(n):
    """delta = theta e^(i phi) of a velocity direction n (3,) in body axes: the total angle
    atan2(|(n_y, n_z)|, n_x) along the cross-flow, as the 6-DOF's aerodynamics take it."""
    cross = np.hypot(n[1], n[2])
    return np.arctan2(cross, n[0]) * (n[1] + 1j * n[2]) / cross


angles = st.floats(1e-3, 0.5)
phases = st.floats(-np.pi, np.pi)
rates = st.floats(-30.0, 30.0)


@settings(max_examples=80, deadline=None)
@given(angles, phases, rates, rates, rates)
def test_the_term_is_the_exact_rate_of_the_total_incidence(theta, phi, p, q, r):
    """With the body turning at omega = (p, q, r) and no force, the velocity direction moves as
    n_dot = -omega x n; the rate of the 6-DOF's delta along it (a central difference) is the
    linear form -i p delta + Omega plus the term, to the series' 1e-6 below 0.5 rad."""
    n = np.array([np.cos(theta), np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi)])
    n_dot = -np.cross([p, q, r], n)
    speed = np.max(np.abs(n_dot))  # no squares: they underflow for the tiniest rates
    h = 1e-7 / speed if speed > 0.0 else 1.0  # a step along n_dot of 1e-7 rad
    exact = (incidence(n + h * n_dot) - incidence(n - h * n_dot)) / (2.0 * h)
    delta, omega = incidence(n), -r + 1j * q
    extra = turn(delta.real, delta.imag, omega.real, omega.imag)
    modelled = -1j * p * delta + omega + complex(*extra)
    scale = abs(p) * theta + abs(omega)
    assert abs(modelled - exact) <= 1e-6 * scale


@settings(max_examples=60, deadline=None)
@given(angles, phases, rates, rates, phases)
def test_the_term_turns_delta_only_and_with_the_body_axes(theta, phi, w_re, w_im, psi):
    """The term is across delta (it changes phi, never theta), vanishes for Omega along delta,
    and turns with the axes about X (an axisymmetric body: delta, Omega -> e^(i psi) delta, e^(i psi) Omega)."""
    delta, omega = theta * np.exp(1j * phi), w_re + 1j * w_im
    extra = complex(*turn(delta.real, delta.imag, omega.real, omega.imag))
    assert abs((extra * np.conj(delta)).real) <= 1e-15 * abs(extra) * theta
    along = complex(*turn(delta.real, delta.imag, (2.0 * delta).real, (2.0 * delta).imag))
    assert abs(along) <= 1e-16
    turned = np.exp(1j * psi)
    rotated = complex(*turn((turned * delta).real, (turned * delta).imag, (turned * omega).real, (turned * omega).imag))
    assert abs(rotated - turned * extra) <= 1e-13 * abs(extra) + 1e-16 * abs(omega) * theta
    assert turn(0.0, 0.0, w_re, w_im) == (0.0, 0.0)


SPEED, ALTITUDE = 12000.0, 32000.0  # about max q of the reference entry
# the reference coefficients, C_A = 0 (frozen: the 6-DOF's force is then normal to the velocity)
COLUMNS = {"entry__altitude_ft": ALTITUDE, "entry__velocity_ft_s": SPEED, "aero__table__0__ca": 0.0,
           "asymmetry__cg_offset_y_ft": 0.0, "asymmetry__cn0": 0.0, "entry__alpha_deg": 0.0, "entry__yaw_rate_rad_s": 0.0}  # fmt: skip
SETTLE_S = 20.0  # the transient decays by e^-20 or more (the damping rate at max q is >= 1/s)


def sixdof_trim(reference, p, cm0, time_s):
    """The 6-DOF's delta (its aerodynamics' total incidence) after time_s at frozen conditions,
    and the dynamic pressure and density there."""
    batch = batch_of(reference, entry__roll_rate_rad_s=p, asymmetry__cm0=cm0, **COLUMNS)
    h = fly(*sixdof.inputs(batch), earth_of(batch), 0.001, time_s, frozen=True)[0]
    u, v, w = (h[-1, six.H_AUX + k] for k in (six.A_U, six.A_VB, six.A_W))
    return incidence(np.array([u, v, w])), h[0, six.H_AUX + six.A_Q], 2.0 * h[0, six.H_AUX + six.A_Q] / SPEED**2


def linear_trim(reference, p, cm0, time_s, qbar, rho):
    """The linear model's delta after time_s at the same frozen conditions."""
    n, step, row = int(round(time_s / 0.05)) + 1, 0.05, reference.aero.table[0]
    held = {k: np.full((1, n), v) for k, v in {"ca": 0.0, "cna": row.cna_per_rad, "cma": row.cma_per_rad,
                                               "cmq": row.cmq_per_rad, "clp": 0.0, "cl0": 0.0}.items()}  # fmt: skip
    flight = FlightConditions(step_s=step, h_ft=np.full((1, n), ALTITUDE), v_ft_s=np.full((1, n), SPEED),
                              gamma_rad=np.zeros((1, n)), rho_slug_ft3=np.full((1, n), rho), q_psf=np.full((1, n), qbar),
                              mach=np.full((1, n), 12.0), last=np.array([n - 1]), **held)  # fmt: skip
    columns = {k.replace("__", "."): [v] for k, v in COLUMNS.items()} | {"entry.roll_rate_rad_s": [p], "asymmetry.cm0": [cm0]}
    h = linear.run(make_batch(with_linear_step(reference, 0.002), columns), keep_history=True, flight=flight).run.history[0]
    return h[-1, kernel.H_BETA] + 1j * h[-1, kernel.H_ALPHA]


@pytest.mark.parametrize("lam, cm0", [(0.5, 4e-3), (0.8, 1.2e-3), (1.2, 1.2e-3)])
def test_the_rolling_trim_at_a_large_incidence_is_the_sixdofs(reference, lam, cm0):
    """Held p at frozen conditions, a trim of 0.09-0.25 rad: the linear model settles within
    0.1 % of the 6-DOF's trim (measured 0.02-0.05 %: the lift at the total incidence, left
    out, docs/linear-model.md), where its small-amplitude trim scaled up (the linear theory,
    theta cot theta = 1) is 0.6-0.8 % off."""
    m = reference.mass
    qbar = sixdof_trim(reference, 1.0, 0.0, 0.001)[1]
    p = lam * trim.critical_roll_rate(reference.aero.table[0].cma_per_rad, qbar, m.reference_area_ft2, m.reference_length_ft,
                                      m.pitch_inertia_slug_ft2, m.roll_inertia_slug_ft2)  # fmt: skip
    theirs, qbar, rho = sixdof_trim(reference, p, cm0, SETTLE_S)
    ours = linear_trim(reference, p, cm0, SETTLE_S, qbar, rho)
    theory = 1e4 * linear_trim(reference, p, 1e-4 * cm0, SETTLE_S, qbar, rho)
    assert abs(theirs) > 0.09
    assert abs(ours - theirs) < 1e-3 * abs(theirs)
    assert abs(theory - theirs) > 5e-3 * abs(theirs)
