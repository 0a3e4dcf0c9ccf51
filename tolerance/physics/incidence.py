"""The kinematics of the total angle of attack at large incidence: what the linear model's
delta_dot = -a delta - i p delta + Omega leaves out where the trim is not small
(docs/linear-model.md, "The incidence at large trims", Eq. L12).

The 6-DOF measures the incidence as the total angle theta = atan2((v^2 + w^2)^(1/2), u) split
along the cross-flow, delta = theta e^(i phi). The velocity direction n of the body obeys
n_dot = -omega x n (the force apart), which for its transverse part sin(theta) e^(i phi) is
exactly -i p sin(theta) e^(i phi) + cos(theta) Omega. Written for delta, with Omega split along
delta (radial, changing theta) and across it (tangential, turning phi):

  delta_dot = -i p delta + Omega_radial + theta cot(theta) Omega_tangential   (Eq. L12)

The linear form takes theta cot(theta) = 1. At the rolling trim the tangential rate is what
carries the body round the velocity, p tan(theta) rather than p theta, so the gyroscopic
moment of a trim of 0.25 rad is 2 % stronger than the linear form's: the resonance sits lower
by theta^2 / 6 in p, which moves an out-of-plane critical C_m0 by 2-8 %.
"""

from __future__ import annotations

from numba import njit

# theta cot(theta) - 1 = theta^2 (G1 + theta^2 (G2 + theta^2 G3)) + O(theta^8): the series
# is within 1e-8 of theta cot(theta) below 0.3 rad, 1e-6 below 0.5 rad (2.4e-4 at 1 rad), with
# no division by theta and none of cot's poles (a diverged run stays finite).
G1, G2, G3 = -1.0 / 3.0, -1.0 / 45.0, -2.0 / 945.0

# Compiled into the linear model's kernel with its options (linear.inlined: contraction of a * b + c).
_inlined = njit(forceinline=True, no_cpython_wrapper=True, error_model="numpy", fastmath={"contract"})


@_inlined
def turn_rate(d_re, d_im, w_re, w_im):
    """s of Eq. L12's term i s delta: (theta cot theta - 1) / theta^2 times Im(Omega delta*) (the
    tangential rate times theta), rad/s, at incidence delta = d_re + i d_im and transverse rate
    Omega = w_re + i w_im."""
    theta2 = d_re * d_re + d_im * d_im
    return (G1 + theta2 * (G2 + theta2 * G3)) * (w_im * d_re - w_re * d_im)


@_inlined
def tangential_turn(d_re, d_im, w_re, w_im):
    """The term Eq. L12 adds to (Re delta_dot, Im delta_dot) at incidence delta = d_re + i d_im
    and transverse rate Omega = w_re + i w_im (rad, rad/s): (theta cot theta - 1) times the part
    of Omega across delta. Zero at delta = 0 and along delta; across it, it changes the
    direction of delta only, never theta."""
    turn = turn_rate(d_re, d_im, w_re, w_im)
    return -turn * d_im, turn * d_re
