"""The analytical roll response program applied to a batch: trajectories, roll integration,
outcome table, and the full history of single vehicles."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pandas as pd

from tolerance.models.batch import Batch, flight_conditions, mostly_distinct, point_masses_of, roll_vehicles
from tolerance.models.declared import DECLARED
from tolerance.models.outcome import outcome_table
from tolerance.physics.observe import RollResult
from tolerance.physics.offset_frame import RollVehicles
from tolerance.physics.roll import integrate_roll
from tolerance.physics.roll_fused import integrate_roll_fused
from tolerance.physics.trajectory import FlightConditions
from tolerance.physics.trim import (
    critical_roll_rate,
    damping_ratio,
    lateral_load_factor,
    nonrolling_trim_alpha,
    nonrolling_trim_beta,
    rolling_trim_tilted,
)
from tolerance.specs.fields import MAX_TRAJECTORIES


class AnalyticalRun(NamedTuple):
    """A batch's run on stored flight conditions: the conditions, its vehicles as the kernel
    takes them, their figures."""

    flight: FlightConditions
    vehicles: RollVehicles
    result: RollResult


def run(batch: Batch, keep_history: bool = False, flight: FlightConditions | None = None) -> AnalyticalRun:
    """Run the batch on stored flight conditions; `flight` may be given when already computed
    for the batch's trajectory groups."""
    if flight is None:
        flight = flight_conditions(batch)
    vehicles = roll_vehicles(batch)
    return AnalyticalRun(flight, vehicles, integrate_roll(flight, vehicles, batch.config.classifier.lock_floor, keep_history))


def outcomes(batch: Batch, flight: FlightConditions | None = None) -> pd.DataFrame:
    """The outcome table of every vehicle of the batch (no histories kept).

    Vehicles that share trajectories fly stored flight conditions, computed once per
    trajectory group, in pieces of at most MAX_TRAJECTORIES groups to bound their memory;
    a batch of mostly distinct trajectories integrates each alongside its roll (the same
    steps: a vehicle's figures are the same either way)."""
    if flight is None and mostly_distinct(batch):
        entries = point_masses_of(batch, np.arange(batch.n))
        vehicles = roll_vehicles(batch, own_trajectories=True)
        return outcome_table(batch, integrate_roll_fused(entries, vehicles, batch.config.classifier.lock_floor))
    groups = batch.trajectory_groups.of_vehicle
    n_groups = groups.max(initial=0) + 1
    if flight is not None or n_groups == 1:
        return outcome_table(batch, run(batch, flight=flight).result)
    if n_groups <= MAX_TRAJECTORIES:
        return outcome_table(batch, run(batch).result)
    pieces = [np.flatnonzero(groups // MAX_TRAJECTORIES == k) for k in range(groups.max() // MAX_TRAJECTORIES + 1)]
    table = pd.concat([outcomes(batch.take(rows)) for rows in pieces], ignore_index=True)
    return table.iloc[np.argsort(np.concatenate(pieces), kind="stable")].reset_index(drop=True)


def simulate(batch: Batch, index: int = 0) -> tuple[pd.DataFrame, pd.Series]:
    """History and outcome of one vehicle of the batch. The history has t, h, V, Mach, q, p,
    p_cr, lambda, alpha_T, beta_T, g_N (alpha_T, beta_T in the frame of the c.g. offset, rad)."""
    one = batch.take(np.array([index]))
    flight, veh, result = run(one, keep_history=True)
    steps = np.arange(int(flight.last[0]) // 2 + 1)
    i = 2 * steps
    cond = {name: getattr(flight, name)[0, i] for name in ("q_psf", "rho_slug_ft3", "ca", "cna", "cma", "cmq")}
    v = {name: getattr(veh, name)[0] for name in ("mass_slug", "area_ft2", "length_ft", "inertia_slug_ft2",
                                                 "roll_inertia_slug_ft2", "offset_ft", "cm0", "cn0", "weight_lb")}  # fmt: skip
    p = result.p_history[0, steps]
    pcr = critical_roll_rate(cond["cma"], cond["q_psf"], v["area_ft2"], v["length_ft"], v["inertia_slug_ft2"], v["roll_inertia_slug_ft2"])
    mu = damping_ratio(cond["rho_slug_ft3"], cond["cna"], cond["cmq"], cond["cma"], v["area_ft2"], v["length_ft"],
                       v["mass_slug"], v["inertia_slug_ft2"], v["roll_inertia_slug_ft2"])  # fmt: skip
    a0 = nonrolling_trim_alpha(v["cm0"], cond["cma"])
    b0 = nonrolling_trim_beta(v["cn0"], cond["ca"], v["offset_ft"], cond["cma"], v["length_ft"])
    lam = p / pcr
    lateral = v["inertia_slug_ft2"] - v["roll_inertia_slug_ft2"]
    tilt = [float(np.asarray(getattr(veh, name)).reshape(-1)[0]) / lateral for name in
            ("product_xy_slug_ft2", "product_xz_slug_ft2", "product_yz_slug_ft2", "half_difference_slug_ft2")]  # fmt: skip
    beta_t, alpha_t = rolling_trim_tilted(a0, b0, lam, mu, *tilt)  # Eq. I6; Eqs. 8-10 without tilt
    load = lateral_load_factor(a0, b0, lam, mu, cond["cna"], cond["q_psf"], v["area_ft2"], v["weight_lb"])
    if any(tilt):
        load = cond["cna"] * np.hypot(alpha_t, beta_t) * cond["q_psf"] * v["area_ft2"] / v["weight_lb"]
    history = pd.DataFrame(
        {
            "t_s": steps * result.step_s,
            "h_ft": flight.h_ft[0, i],
            "v_ft_s": flight.v_ft_s[0, i],
            "mach": flight.mach[0, i],
            "q_psf": cond["q_psf"],
            "p_rad_s": p,
            "p_cr_rad_s": pcr,
            "lambda": lam,
            "alpha_t_rad": alpha_t,
            "beta_t_rad": beta_t,
            "g_n": load,
        }
    )
    return history, outcome_table(one, result).iloc[0]


@dataclass(frozen=True)
class AnalyticalModel:
    """The paper's program as a RollModel (tolerance.models.registry)."""

    name: str = "analytical"
    label: str = "analytical program"
    cost: float = 1.0
    bench_size: int = 100_000
    bench_unit: str = "vehicles"
    represents: tuple[str, ...] = DECLARED["analytical"].represents
    settles: tuple[str, ...] = DECLARED["analytical"].settles

    def outcomes(self, batch: Batch, flight: FlightConditions | None = None) -> pd.DataFrame:
        return outcomes(batch, flight)

    def simulate(self, batch: Batch, index: int = 0) -> tuple[pd.DataFrame, pd.Series]:
        return simulate(batch, index)


MODEL = AnalyticalModel()
