"""The 6-DOF check applied to a batch: the same outcome table and history columns as the
analytical program (tolerance.models.analytical), from a rigid-body simulation.

Max q: the classifier needs the max-q step before a run ends, so it is taken from the matching
point-mass trajectory (the one the analytical program flies, refined between samples by a
parabola through the three highest), rounded to the 6-DOF step. The 6-DOF's own dynamic
pressure peaks within 0.05 s of it, even when the induced drag of a large rolling trim lowers
the peak by 2.5 % (tests/unit/test_sixdof.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from tolerance.models.batch import (
    Batch,
    aero_tables,
    atmosphere_of,
    body_inertia,
    earth_of,
    flight_conditions,
    make_batch,
)
from tolerance.models.declared import EVERY_FIELD
from tolerance.models.outcome import outcome_table
from tolerance.physics import sixdof as six
from tolerance.physics.aero import AeroTables
from tolerance.physics.atmosphere import AtmosphereTable, tabulate_distinct
from tolerance.physics.inertia import inertia_tensor
from tolerance.physics.observe import RollResult
from tolerance.physics.offset_frame import turn_about_x
from tolerance.physics.trajectory import TABLE_MARGIN_FT, FlightConditions
from tolerance.specs.vehicle import VehicleConfig
from tolerance.units import RAD_PER_DEG

COMPILE_STEPS = 4  # steps of compile_kernels' flight


def inputs(batch: Batch) -> tuple[np.ndarray, six.RigidVehicles, AeroTables, AtmosphereTable]:
    """The physics inputs of a batch: entry states (n, six.N_STATE), vehicles, aero tables (n rows),
    atmosphere tables."""
    table, atm = tabulate_distinct(atmosphere_of(batch, np.arange(batch.n)), batch.n, -TABLE_MARGIN_FT,
                                   float(batch["entry.altitude_ft"].max()) + TABLE_MARGIN_FT)  # fmt: skip
    dy, dz = batch["asymmetry.cg_offset_y_ft"], batch["asymmetry.cg_offset_z_ft"]
    vehicles = six.RigidVehicles(
        mass_slug=batch["mass.mass_slug"],
        inertia=inertia_tensor(*body_inertia(batch)),
        area_ft2=batch["mass.reference_area_ft2"],
        length_ft=batch["mass.reference_length_ft"],
        cg_offset_y_ft=dy,
        cg_offset_z_ft=dz,
        cm0=batch["asymmetry.cm0"],
        cn0=batch["asymmetry.cn0"],
        weight_lb=batch["mass.mass_slug"] * batch.config.earth.gravity_ft_s2,
        p0_rad_s=batch["entry.roll_rate_rad_s"],
        atmosphere=atm,
    )
    state0 = six.initial_state(
        batch["entry.altitude_ft"], batch["entry.velocity_ft_s"], batch["entry.flight_path_angle_deg"] * RAD_PER_DEG,
        batch["entry.alpha_deg"] * RAD_PER_DEG, batch["entry.beta_deg"] * RAD_PER_DEG, batch["entry.roll_rate_rad_s"],
        batch["entry.pitch_rate_rad_s"], batch["entry.yaw_rate_rad_s"], np.arctan2(dz, dy),
    )  # fmt: skip
    return state0, vehicles, aero_tables(batch, np.arange(batch.n)), table


def integrate(batch: Batch, history_stride: int = 0, flight: FlightConditions | None = None) -> six.SixDofRun:
    """The 6-DOF run of a batch; `flight` may be given when already computed for its trajectory groups."""
    flight = flight_conditions(batch) if flight is None else flight
    steps = max_q_steps(batch, flight, batch.config.numerics.sixdof_step_s)
    return _integrate(batch, history_stride, steps, batch.config.numerics.max_time_s)


def _integrate(batch: Batch, history_stride: int, max_q_step: np.ndarray, max_time_s: float) -> six.SixDofRun:
    numerics = batch.config.numerics
    state0, vehicles, aero, table = inputs(batch)
    return six.integrate_sixdof(
        state0, vehicles, aero, table, earth_of(batch), numerics.sixdof_step_s, max_time_s, numerics.end_altitude_ft,
        max_q_step, batch.config.classifier.lock_floor, history_stride,
    )  # fmt: skip


def compile_kernels(config: VehicleConfig) -> None:
    """The 6-DOF's kernels compiled, or loaded from the numba cache, without the point-mass
    trajectory that a run takes its max q from: the nominal vehicle over a few steps, with
    the arguments of every run (the same compiled kernels)."""
    dt = config.numerics.sixdof_step_s
    _integrate(make_batch(config), 0, np.full(1, np.iinfo(np.int64).max), COMPILE_STEPS * dt)


def max_q_steps(batch: Batch, flight: FlightConditions, dt: float) -> np.ndarray:
    """Max-q step of each vehicle (n,), the point-mass max-q time rounded to the 6-DOF step;
    where that is the end of the point-mass run, the end of the 6-DOF run (integrate_sixdof
    clips the step to each run's last)."""
    steps = np.rint(flight.max_q_time_s() / dt).astype(np.int64)
    steps[flight.max_q_index() == flight.last] = np.iinfo(np.int64).max
    return steps[batch.trajectory_groups.of_vehicle]


def run(batch: Batch, keep_history: bool = False, flight: FlightConditions | None = None) -> RollResult:
    """Figures of every vehicle; with keep_history, p at every 6-DOF step (n, n_steps) rad/s
    (a few MB per vehicle: for single vehicles and small batches)."""
    out = integrate(batch, 1 if keep_history else 0, flight)
    history = out.history[:, :, six.H_ROLL_RATE] if keep_history else None
    return RollResult.from_observations(out.obs, out.step_s, out.max_q_step, history)


def outcomes(batch: Batch, flight: FlightConditions | None = None) -> pd.DataFrame:
    """The outcome table of every vehicle (tolerance.models.outcome.outcome_table, as the analytical model)."""
    return outcome_table(batch, run(batch, flight=flight))


def simulate(batch: Batch, index: int = 0) -> tuple[pd.DataFrame, pd.Series]:
    """History (see history()) and outcome row of one vehicle of the batch, from one run."""
    one = batch.take(np.array([index]))
    flight = flight_conditions(one)
    out = integrate(one, _roll_stride(one), flight)
    result = RollResult.from_observations(out.obs, out.step_s, out.max_q_step)
    return _history_table(one, out.history[0]), outcome_table(one, result).iloc[0]


def _roll_stride(batch: Batch) -> int:
    numerics = batch.config.numerics
    return max(int(round(numerics.roll_step_s / numerics.sixdof_step_s)), 1)


def _history_table(one: Batch, h: np.ndarray) -> pd.DataFrame:
    angle = float(np.arctan2(one["asymmetry.cg_offset_z_ft"][0], one["asymmetry.cg_offset_y_ft"][0]))
    u, v, w = h[:, six.H_AUX + six.A_U], h[:, six.H_AUX + six.A_VB], h[:, six.H_AUX + six.A_W]
    v_off, w_off = turn_about_x(v, w, angle)
    speed = h[:, six.H_AUX + six.A_V]
    p, pcr = h[:, six.H_ROLL_RATE], h[:, six.H_PCR]
    return pd.DataFrame(
        {
            "t_s": h[:, six.H_T],
            "h_ft": h[:, six.H_AUX + six.A_H],
            "v_ft_s": np.linalg.norm(h[:, six.H_VELOCITY], axis=1),
            "mach": h[:, six.H_AUX + six.A_MACH],
            "q_psf": h[:, six.H_AUX + six.A_Q],
            "p_rad_s": p,
            "p_cr_rad_s": pcr,
            "lambda": p / pcr,
            "alpha_t_rad": np.arctan2(w_off, u),
            "beta_t_rad": np.arcsin(v_off / speed),
            "g_n": h[:, six.H_AUX + six.A_GN],
        }
    )


@dataclass(frozen=True)
class SixDofModel:
    """The rigid-body simulation as a RollModel (tolerance.models.registry)."""

    name: str = "sixdof"
    label: str = "6-DOF"
    cost: float = 1000.0
    bench_size: int = 1_000
    bench_unit: str = "runs"
    represents: tuple[str, ...] = EVERY_FIELD

    def outcomes(self, batch: Batch, flight: FlightConditions | None = None) -> pd.DataFrame:
        return outcomes(batch, flight)

    def simulate(self, batch: Batch, index: int = 0) -> tuple[pd.DataFrame, pd.Series]:
        return simulate(batch, index)

    def compile_kernels(self, config: VehicleConfig) -> None:
        compile_kernels(config)


MODEL = SixDofModel()
