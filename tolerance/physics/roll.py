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


def rotate_to_offset_frame(dy, dz, cm0, cn0):
    """Rotate about X so the c.g. offset lies along +Y (the paper: 'a simple rotation of the
    axes'). The trim-moment vector (C_m0 about Y, C_n0 about Z) turns with it.
    Returns (|offset|, C_m0', C_n0'), arrays of the broadcast shape."""
    dy, dz, cm0, cn0 = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (dy, dz, cm0, cn0)))
    offset = np.hypot(dy, dz)
    angle = np.arctan2(dz, dy)
    c, s = np.cos(angle), np.sin(angle)
    return offset, c * cm0 + s * cn0, -s * cm0 + c * cn0


@njit(cache=True, error_model="numpy")
def _rate(p, i, g, v, q, rho, ca, cna, cma, cmq, mass, area, d, inertia, roll_inertia, dy, cm0, cn0):
    pcr = critical_roll_rate(cma[g, i], q[g, i], area[v], d[v], inertia[v], roll_inertia[v])
    mu = damping_ratio(rho[g, i], cna[g, i], cmq[g, i], cma[g, i], area[v], d[v], mass[v], inertia[v], roll_inertia[v])
    a0 = nonrolling_trim_alpha(cm0[v], cma[g, i])
    b0 = nonrolling_trim_beta(cn0[v], ca[g, i], dy[v], cma[g, i], d[v])
    alpha_t = rolling_trim_alpha(a0, b0, p / pcr, mu)
    return roll_acceleration(alpha_t, cna[g, i], dy[v], q[g, i], area[v], roll_inertia[v])


@njit(parallel=True, cache=True, error_model="numpy")
def _roll_kernel(
    q, rho, ca, cna, cma, cmq, last_step, max_q_step, dt,
    traj, order, block_lo, block_hi,
    mass, area, d, inertia, roll_inertia, weight, dy, cm0, cn0, p0,
    lock_floor, obs, history,
):  # fmt: skip
    keep = history.shape[0] == p0.size
    for b in prange(block_lo.size):
        lo, hi = block_lo[b], block_hi[b]
        m = hi - lo
        vs = order[lo:hi]
        p = np.empty(m)
        for j in range(m):
            p[j] = p0[vs[j]]
        g = traj[vs[0]]
        for k in range(last_step[g] + 1):
            i = 2 * k
            for j in range(m):
                v = vs[j]
                pcr = critical_roll_rate(cma[g, i], q[g, i], area[v], d[v], inertia[v], roll_inertia[v])
                mu = damping_ratio(rho[g, i], cna[g, i], cmq[g, i], cma[g, i], area[v], d[v], mass[v], inertia[v], roll_inertia[v])
                lam = p[j] / pcr
                a0 = nonrolling_trim_alpha(cm0[v], cma[g, i])
                b0 = nonrolling_trim_beta(cn0[v], ca[g, i], dy[v], cma[g, i], d[v])
                gn = lateral_load_factor(a0, b0, lam, mu, cna[g, i], q[g, i], area[v], weight[v])
                observe_step(obs, v, k, max_q_step[g], p[j], p0[v], pcr, gn, lock_floor)
                if keep:
                    history[v, k] = p[j]
            if k == last_step[g]:
                break
            for j in range(m):
                v = vs[j]
                args = (g, v, q, rho, ca, cna, cma, cmq, mass, area, d, inertia, roll_inertia, dy, cm0, cn0)
                x = p[j]
                k1 = _rate(x, i, *args)
                k2 = _rate(x + 0.5 * dt * k1, i + 1, *args)
                k3 = _rate(x + 0.5 * dt * k2, i + 1, *args)
                k4 = _rate(x + dt * k3, i + 2, *args)
                p[j] = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _blocks(traj: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vehicles ordered by trajectory, cut into blocks of at most BLOCK that share one."""
    order = np.argsort(traj, kind="stable")
    bounds = np.flatnonzero(np.diff(traj[order])) + 1
    starts = np.concatenate([[0], bounds])
    stops = np.concatenate([bounds, [traj.size]])
    lo = [np.arange(a, b, BLOCK) for a, b in zip(starts, stops)]
    hi = [np.minimum(x + BLOCK, b) for x, b in zip(lo, stops)]
    return order, np.concatenate(lo), np.concatenate(hi)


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
    order, lo, hi = _blocks(traj)
    fields = ("mass_slug", "area_ft2", "length_ft", "inertia_slug_ft2", "roll_inertia_slug_ft2",
              "weight_lb", "offset_ft", "cm0", "cn0", "p0_rad_s")  # fmt: skip
    per_vehicle = [np.ascontiguousarray(getattr(vehicles, f), dtype=float) for f in fields]
    obs = new_observations(n)
    _roll_kernel(
        flight.q_psf, flight.rho_slug_ft3, flight.ca, flight.cna, flight.cma, flight.cmq,
        last_step, max_q_step, dt, traj, order, lo, hi, *per_vehicle, lock_floor, obs, history,
    )  # fmt: skip
    return RollResult.from_observations(obs, dt, max_q_step[traj], history if keep_history else None)
