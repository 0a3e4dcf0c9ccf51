"""The analytical roll response program (Eqs. 21-22): p(t) of a batch of vehicles on their
point-mass trajectories, the rolling trim following p quasi-statically.

Only p is integrated, by RK4 with the roll step; the trajectory (sampled at half that step) is
shared by every vehicle that flies it. The compiled kernel walks blocks of vehicles that share
one trajectory, the time loop outside and the vehicles inside, so that the inner loop runs
across the batch (SIMD) and blocks spread over the cores. Besides p it keeps, per vehicle,
the figures the classifier needs, so a large batch never stores histories.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from tolerance.physics.observe import RollResult, new_observations, observe_step
from tolerance.physics.trajectory import FlightConditions
from tolerance.physics.trim import (
    critical_roll_rate,
    damping_ratio,
    lateral_load_factor,
    nonrolling_trim_alpha,
    nonrolling_trim_beta,
    roll_acceleration,
    roll_damping_rate,
    rolling_trim_alpha,
)

BLOCK = 512


@dataclass(frozen=True)
class RollVehicles:
    """n vehicles in the frame of their c.g. offset (offset along +Y).

    traj : (n,) int, row of the FlightConditions each flies; the rest (n,) float:
    mass_slug, area_ft2, length_ft (d), inertia_slug_ft2 (I), roll_inertia_slug_ft2 (I_x),
    weight_lb, offset_ft (|c.g. offset| >= 0), cm0, cn0 (offset frame), p0_rad_s."""

    traj: np.ndarray
    mass_slug: np.ndarray
    area_ft2: np.ndarray
    length_ft: np.ndarray
    inertia_slug_ft2: np.ndarray
    roll_inertia_slug_ft2: np.ndarray
    weight_lb: np.ndarray
    offset_ft: np.ndarray
    cm0: np.ndarray
    cn0: np.ndarray
    p0_rad_s: np.ndarray


def turn_about_x(y, z, angle):
    """The (y, z) components of a vector in axes turned by `angle` about X (from +Y toward +Z)."""
    c, s = np.cos(angle), np.sin(angle)
    return c * y + s * z, -s * y + c * z


def rotate_to_offset_frame(dy, dz, cm0, cn0):
    """Rotate about X so the c.g. offset lies along +Y (the paper: 'a simple rotation of the
    axes'). The trim-moment vector (C_m0 about Y, C_n0 about Z) turns with it.
    Returns (|offset|, C_m0', C_n0'), arrays of the broadcast shape."""
    dy, dz, cm0, cn0 = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (dy, dz, cm0, cn0)))
    return (np.hypot(dy, dz), *turn_about_x(cm0, cn0, np.arctan2(dz, dy)))


@njit(cache=True, error_model="numpy")
def _conditions(i, g, same, q, rho, v, ca, cna, cma, cmq, clp, c, pcr, mu, alpha0, beta0, damp):
    """p_cr, mu (Eqs. 17-18), the non-rolling trim (Eqs. 11-12) and the roll damping rate of a
    block's vehicles at sample i, into pcr, mu, alpha0, beta0, damp (m,). `same`: the block
    shares mass properties, so p_cr, mu and the damping are computed once."""
    mass, area, d, inertia, roll_inertia, _, dy, cm0, cn0, _ = c
    qi, cmai = q[g, i], cma[g, i]
    if same:
        pcr[:] = critical_roll_rate(cmai, qi, area[0], d[0], inertia[0], roll_inertia[0])
        mu[:] = damping_ratio(rho[g, i], cna[g, i], cmq[g, i], cmai, area[0], d[0], mass[0], inertia[0], roll_inertia[0])
        damp[:] = roll_damping_rate(clp[g, i], d[0], v[g, i], qi, area[0], roll_inertia[0])
    else:
        for j in range(pcr.size):
            pcr[j] = critical_roll_rate(cmai, qi, area[j], d[j], inertia[j], roll_inertia[j])
            mu[j] = damping_ratio(rho[g, i], cna[g, i], cmq[g, i], cmai, area[j], d[j], mass[j], inertia[j], roll_inertia[j])
            damp[j] = roll_damping_rate(clp[g, i], d[j], v[g, i], qi, area[j], roll_inertia[j])
    for j in range(pcr.size):
        alpha0[j] = nonrolling_trim_alpha(cm0[j], cmai)
        beta0[j] = nonrolling_trim_beta(cn0[j], ca[g, i], dy[j], cmai, d[j])


@njit(cache=True, error_model="numpy")
def _rate(p, pcr, mu, alpha0, beta0, damp, cna, dy, q, area, roll_inertia):
    """p_dot of one vehicle (Eq. 15 in the compact form, Eq. 21), plus roll damping."""
    alpha_t = rolling_trim_alpha(alpha0, beta0, p / pcr, mu)
    return roll_acceleration(alpha_t, cna, dy, q, area, roll_inertia) + damp * p


@njit(parallel=True, cache=True, error_model="numpy")
def _roll_kernel(
    q, rho, v, ca, cna, cma, cmq, clp, last_step, max_q_step, dt,
    traj, order, block_lo, block_hi, block_same, per_vehicle,
    lock_floor, obs, history,
):  # fmt: skip
    """per_vehicle : (10, n) rows mass, area, d, I, I_x, weight, dY, C_m0, C_n0, p_i.
    Conditions at the three RK4 samples of a step are kept in rows 0, 1, 2 of `at`."""
    keep = history.shape[0] == order.size
    for b in prange(block_lo.size):
        vs = order[block_lo[b] : block_hi[b]]
        m = vs.size
        g = traj[vs[0]]
        # Contiguous copies of the block's vehicles, so the loops over j vectorise.
        c = np.empty((per_vehicle.shape[0], m))
        ob = np.empty((obs.shape[0], m))
        for j in range(m):
            c[:, j] = per_vehicle[:, vs[j]]
            ob[:, j] = obs[:, vs[j]]
        area, roll_inertia, weight, dy, p0 = c[1], c[4], c[5], c[6], c[9]
        p = p0.copy()
        at = np.empty((3, 5, m))  # sample, (p_cr, mu, alpha_0, beta_0, roll damping rate), vehicle
        _conditions(0, g, block_same[b], q, rho, v, ca, cna, cma, cmq, clp, c, at[0, 0], at[0, 1], at[0, 2], at[0, 3], at[0, 4])
        for k in range(last_step[g] + 1):
            i = 2 * k
            pcr, mu, al, be = at[0, 0], at[0, 1], at[0, 2], at[0, 3]
            for j in range(m):
                gn = lateral_load_factor(al[j], be[j], p[j] / pcr[j], mu[j], cna[g, i], q[g, i], area[j], weight[j])
                observe_step(ob, j, k, max_q_step[g], p[j], p0[j], pcr[j], gn, lock_floor)
            if keep:
                for j in range(m):
                    history[vs[j], k] = p[j]
            if k == last_step[g]:
                break
            for h in (1, 2):
                _conditions(
                    i + h, g, block_same[b], q, rho, v, ca, cna, cma, cmq, clp, c, at[h, 0], at[h, 1], at[h, 2], at[h, 3], at[h, 4]
                )
            n0, n1, n2 = cna[g, i], cna[g, i + 1], cna[g, i + 2]
            q0, q1, q2 = q[g, i], q[g, i + 1], q[g, i + 2]
            s0, s1, s2 = at[0], at[1], at[2]
            for j in range(m):
                x = p[j]
                k1 = _rate(x, s0[0, j], s0[1, j], s0[2, j], s0[3, j], s0[4, j], n0, dy[j], q0, area[j], roll_inertia[j])
                x1 = x + 0.5 * dt * k1
                k2 = _rate(x1, s1[0, j], s1[1, j], s1[2, j], s1[3, j], s1[4, j], n1, dy[j], q1, area[j], roll_inertia[j])
                x2 = x + 0.5 * dt * k2
                k3 = _rate(x2, s1[0, j], s1[1, j], s1[2, j], s1[3, j], s1[4, j], n1, dy[j], q1, area[j], roll_inertia[j])
                x3 = x + dt * k3
                k4 = _rate(x3, s2[0, j], s2[1, j], s2[2, j], s2[3, j], s2[4, j], n2, dy[j], q2, area[j], roll_inertia[j])
                p[j] = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            at[0] = at[2]
        for j in range(m):
            obs[:, vs[j]] = ob[:, j]


def _blocks(traj: np.ndarray, per_vehicle: np.ndarray):
    """Vehicles ordered by trajectory, then by mass properties (rows 0-5 of per_vehicle), cut
    into blocks of at most BLOCK that share one trajectory; `same` marks blocks whose vehicles
    also share their mass properties."""
    order = np.lexsort((*per_vehicle[5::-1], traj))
    bounds = np.flatnonzero(np.diff(traj[order])) + 1
    starts = np.concatenate([[0], bounds])
    stops = np.concatenate([bounds, [traj.size]])
    lo = np.concatenate([np.arange(a, b, BLOCK) for a, b in zip(starts, stops)])
    hi = np.concatenate([np.minimum(np.arange(a, b, BLOCK) + BLOCK, b) for a, b in zip(starts, stops)])
    props = per_vehicle[:6, order]
    same = np.array([np.all(props[:, a:b] == props[:, a : a + 1]) for a, b in zip(lo, hi)])
    return order, lo, hi, same


def integrate_roll(
    flight: FlightConditions, vehicles: RollVehicles, lock_floor: float, keep_history: bool = False
) -> RollResult:
    """Integrate p(t) for every vehicle (Eq. 21) by RK4 with twice the flight-conditions step.

    flight : sampled every step_s / 2 of the roll step; vehicles.traj indexes its rows."""
    dt = 2.0 * flight.step_s
    last_step = flight.last // 2
    max_q_step = np.minimum((flight.max_q_index() + 1) // 2, last_step)
    traj = np.ascontiguousarray(vehicles.traj, dtype=np.int64)
    n = traj.size
    history = np.zeros((n, int(last_step.max()) + 1) if keep_history else (0, 0))
    fields = ("mass_slug", "area_ft2", "length_ft", "inertia_slug_ft2", "roll_inertia_slug_ft2",
              "weight_lb", "offset_ft", "cm0", "cn0", "p0_rad_s")  # fmt: skip
    per_vehicle = np.stack([np.broadcast_to(np.asarray(getattr(vehicles, f), dtype=float), (n,)) for f in fields])
    order, lo, hi, same = _blocks(traj, per_vehicle)
    obs = new_observations(n)
    _roll_kernel(
        flight.q_psf, flight.rho_slug_ft3, flight.v_ft_s, flight.ca, flight.cna, flight.cma, flight.cmq, flight.clp,
        last_step, max_q_step, dt, traj, order, lo, hi, same, per_vehicle, lock_floor, obs, history,
    )  # fmt: skip
    return RollResult.from_observations(obs, dt, max_q_step[traj], history if keep_history else None)
