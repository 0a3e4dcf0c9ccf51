"""The linear-dynamic roll model applied to a batch (tolerance.physics.linear): the angular
motion integrated along the point-mass trajectory, with the same outcome table and history
columns as the other models. Max q for the classifier is the 6-DOF's: the point-mass max-q time
refined by a parabola (FlightConditions.max_q_time_s), rounded to the linear step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pandas as pd

from tolerance.models.batch import Batch, flight_conditions, mostly_distinct, point_masses_of, roll_vehicles
from tolerance.models.declared import DECLARED
from tolerance.models.outcome import outcome_table
from tolerance.physics import linear, linear_fused
from tolerance.physics.linear_constants import AngularState, entry_angular_state
from tolerance.physics.offset_frame import RollVehicles
from tolerance.physics.trajectory import FlightConditions
from tolerance.specs.loading import SpecError
from tolerance.units import RAD_PER_DEG


def entry_state(batch: Batch) -> AngularState:
    """The entry attitude and rates of every vehicle in the frame of its c.g. offset."""
    angle = np.arctan2(batch["asymmetry.cg_offset_z_ft"], batch["asymmetry.cg_offset_y_ft"])
    return entry_angular_state(batch["entry.alpha_deg"] * RAD_PER_DEG, batch["entry.beta_deg"] * RAD_PER_DEG,
                               batch["entry.pitch_rate_rad_s"], batch["entry.yaw_rate_rad_s"], angle)  # fmt: skip


def check_step(batch: Batch, stiffness: np.ndarray, vehicles: RollVehicles, roll_rate_rad_s=None) -> None:
    """Refuse a step beyond RK4's stability for the fastest angular mode along the trajectories
    (stiffness: linear.peak_stiffness): before a run at the roll rates a run may reach, after
    it at those it reached."""
    step = batch.config.numerics.linear_step_s
    fastest = float(np.max(linear.fastest_frequency(stiffness, vehicles, roll_rate_rad_s)))
    if step * fastest <= linear.RK4_LIMIT:  # False for NaN too
        return
    field = f"`numerics.linear_step_s` = {step:g} s is beyond RK4's stability for the linear model"
    largest = linear.RK4_LIMIT / fastest
    if roll_rate_rad_s is None:
        raise SpecError(f"{field}: its fastest angular mode along the trajectory ({fastest:.0f} rad/s) allows at most "
                        f"{largest:.4g} s; choose a shorter step")  # fmt: skip
    # a roll rate no step holds: inputs far beyond a re-entry vehicle's as likely as a long step
    there = (f"at most {largest:.4g} s is stable there; choose a shorter step" if largest > 1e-6 else
             "the run diverged; check the tolerances' ranges (an asymmetry, a roll torque or an inertia far beyond a "
             "re-entry vehicle's; `tolerance validate` lists them), or choose a shorter step")  # fmt: skip
    raise SpecError(f"{field} at the roll rate a vehicle reached ({np.max(roll_rate_rad_s):.3g} rad/s): {there}")


class StoredRun(NamedTuple):
    """A batch's run on stored flight conditions: the conditions and the kernel's run."""

    flight: FlightConditions
    run: linear.LinearRun


def run(batch: Batch, keep_history: bool = False, flight: FlightConditions | None = None) -> StoredRun:
    """The flight conditions and the run of the batch on them (stored); `flight` may be given
    when already computed for its trajectory groups."""
    flight = flight_conditions(batch) if flight is None else flight
    vehicles = roll_vehicles(batch)
    stiffness = linear.peak_stiffness(flight, vehicles.traj)
    check_step(batch, stiffness, vehicles)
    out = linear.integrate_linear(flight, vehicles, entry_state(batch), batch.config.numerics.linear_step_s,
                                  flight.max_q_time_s(), batch.config.classifier.lock_floor, keep_history)  # fmt: skip
    check_step(batch, stiffness, vehicles, out.max_roll_rate_rad_s)
    return StoredRun(flight, out)


def run_fused(batch: Batch) -> linear.LinearRun:
    """The run of a batch whose vehicles each integrate their own point-mass trajectory
    alongside (linear_fused), the step checked after it as `run` checks it before and after."""
    vehicles = roll_vehicles(batch)
    numerics = batch.config.numerics
    out, stiffness = linear_fused.integrate_linear_fused(point_masses_of(batch, np.arange(batch.n)), vehicles, entry_state(batch),
                                                         numerics.linear_step_s, batch.config.classifier.lock_floor)  # fmt: skip
    check_step(batch, stiffness, vehicles)
    check_step(batch, stiffness, vehicles, out.max_roll_rate_rad_s)
    return out


def fused(batch: Batch) -> bool:
    """Fly the batch fused: its vehicles mostly on trajectories of their own (batch.mostly_distinct),
    and a linear step at most the roll step (twice the trajectory's, what the fused kernel takes)."""
    numerics = batch.config.numerics
    return numerics.linear_step_s <= numerics.roll_step_s and mostly_distinct(batch)


def outcomes(batch: Batch, flight: FlightConditions | None = None) -> pd.DataFrame:
    """The outcome table of every vehicle (tolerance.models.outcome.outcome_table): fused when
    no flight conditions are given and `fused` says so (the same figures to the bit)."""
    out = run_fused(batch) if flight is None and fused(batch) else run(batch, flight=flight).run
    return outcome_table(batch, out.result)


def simulate(batch: Batch, index: int = 0) -> tuple[pd.DataFrame, pd.Series]:
    """History and outcome row of one vehicle; the history every roll step (every linear
    step, when that is longer), alpha_T, beta_T the actual incidence in the offset frame."""
    one = batch.take(np.array([index]))
    flight, out = run(one, keep_history=True)
    numerics = one.config.numerics
    stride = max(int(round(numerics.roll_step_s / numerics.linear_step_s)), 1)
    h = out.history[0, ::stride]
    t = np.arange(0, out.history.shape[1], stride) * numerics.linear_step_s
    # The kernel's own rule for the flight conditions between samples: linear in time.
    at = {name: np.interp(t, flight.t_s, getattr(flight, name)[0]) for name in ("h_ft", "v_ft_s", "mach", "q_psf")}
    table = pd.DataFrame(
        {
            "t_s": t,
            **at,
            "p_rad_s": h[:, linear.H_P],
            "p_cr_rad_s": h[:, linear.H_PCR],
            "lambda": h[:, linear.H_P] / h[:, linear.H_PCR],
            "alpha_t_rad": h[:, linear.H_ALPHA],
            "beta_t_rad": h[:, linear.H_BETA],
            "g_n": h[:, linear.H_LOAD],
        }
    )
    return table, outcome_table(one, out.result).iloc[0]


@dataclass(frozen=True)
class LinearModel:
    """The linear-dynamic model as a RollModel (tolerance.models.registry)."""

    name: str = "linear"
    label: str = "linear-dynamic model"
    cost: float = 2.0
    bench_size: int = 100_000
    bench_unit: str = "vehicles"
    represents: tuple[str, ...] = DECLARED["linear"].represents

    def outcomes(self, batch: Batch, flight: FlightConditions | None = None) -> pd.DataFrame:
        return outcomes(batch, flight)

    def simulate(self, batch: Batch, index: int = 0) -> tuple[pd.DataFrame, pd.Series]:
        return simulate(batch, index)


MODEL = LinearModel()
