"""JSBSim as a RollModel: each vehicle of a batch flown by JSBSim (one process per core, joblib),
its histories judged by our rule (tolerance.physics.observe, .classify) as the 6-DOF's are.

Max q is taken, as for the 6-DOF, from the matching point-mass trajectory, rounded to the
JSBSim step (tolerance.models.sixdof.max_q_steps); p_cr is Eq. 18 with JSBSim's q and C_m_alpha
at each step, g_N its lateral aerodynamic force over the weight.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import pandas as pd
from joblib import Parallel, delayed

from tolerance.models import sixdof
from tolerance.models.batch import Batch, flight_conditions
from tolerance.models.declared import EVERY_FIELD
from tolerance.models.jsbsim.aircraft import aircraft_xml
from tolerance.models.jsbsim.flight import STEP_S, fly, initial_conditions
from tolerance.models.outcome import outcome_table
from tolerance.models.recorded import critical_rate, observe_history, result
from tolerance.physics.observe import RollResult
from tolerance.physics.offset_frame import turn_about_x
from tolerance.physics.trajectory import FlightConditions
from tolerance.specs.loading import SpecError

JOBS_VARIABLE = "TOLERANCE_JSBSIM_JOBS"  # processes (default: one per core)


def _fly_one(one: Batch, state0: np.ndarray, max_q_step: int, stride: int = 0, name: str = "vehicle 0"):
    """Fly vehicle 0 of `one` (`name` in messages): (figures (N_OBS,), the max-q step they take,
    the per-step records with p_cr and g_n added, the strided history records)."""
    numerics = one.config.numerics
    steps, history = fly(aircraft_xml(one, 0), initial_conditions(state0), numerics.max_time_s, numerics.end_altitude_ft, stride)
    steps["p_cr_rad_s"] = critical_rate(one, steps["q_psf"], steps["cma"])
    steps["g_n"] = np.hypot(steps["fy_lb"], steps["fz_lb"]) / (one["mass.mass_slug"][0] * one.config.earth.gravity_ft_s2)
    finite = np.isfinite(steps["p_rad_s"]) & np.isfinite(steps["p_cr_rad_s"]) & np.isfinite(steps["g_n"])
    if not finite.all():
        raise SpecError(f"JSBSim's run of {name} became NaN or infinite at t = {np.argmin(finite) * STEP_S:g} s;"
                        " no result was made from the batch")
    obs, max_q_step = observe_history(one, steps["p_rad_s"], steps["p_cr_rad_s"], steps["g_n"], max_q_step)
    return obs, max_q_step, steps, history


def _observe_one(one: Batch, state0: np.ndarray, max_q_step: int, name: str):
    """(figures, max-q step) of one vehicle's run: _fly_one without the per-step records
    (megabytes per vehicle), so that a worker sends back only what run() keeps."""
    return _fly_one(one, state0, max_q_step, 0, name)[:2]


def jobs(n: int) -> int:
    """Processes for n vehicles: $TOLERANCE_JSBSIM_JOBS, else one per core, at most n."""
    value = os.environ.get(JOBS_VARIABLE, "")
    wanted = int(value) if value.strip().isdigit() and int(value) > 0 else (os.cpu_count() or 1)
    return max(1, min(wanted, n))


def run(batch: Batch, flight: FlightConditions | None = None, ids: np.ndarray | None = None) -> RollResult:
    """Figures of every vehicle of the batch, one JSBSim run each; `ids` (n,) the sample ids
    that messages name them by (default: "vehicle i")."""
    flight = flight_conditions(batch) if flight is None else flight
    max_q = sixdof.max_q_steps(batch, flight, STEP_S)
    state0 = sixdof.inputs(batch)[0]
    names = [f"vehicle {i}" for i in range(batch.n)] if ids is None else [f"sample {i}" for i in ids]
    work = [delayed(_observe_one)(batch.take(np.array([i])), state0[i], max_q[i], names[i]) for i in range(batch.n)]
    done = Parallel(n_jobs=jobs(batch.n))(work)
    return result([d[0] for d in done], STEP_S, [d[1] for d in done])


def outcomes(batch: Batch, flight: FlightConditions | None = None, ids: np.ndarray | None = None) -> pd.DataFrame:
    return outcome_table(batch, run(batch, flight, ids))


def simulate(batch: Batch, index: int = 0) -> tuple[pd.DataFrame, pd.Series]:
    """History (the 6-DOF's columns, every roll step) and outcome row of one vehicle."""
    one = batch.take(np.array([index]))
    stride = max(int(round(one.config.numerics.roll_step_s / STEP_S)), 1)
    max_q = sixdof.max_q_steps(one, flight_conditions(one), STEP_S)[0]
    obs, max_q_step, steps, extra = _fly_one(one, sixdof.inputs(one)[0][0], max_q, stride, f"vehicle {index}")
    figures = result([obs], STEP_S, [max_q_step])
    angle = float(np.arctan2(one["asymmetry.cg_offset_z_ft"][0], one["asymmetry.cg_offset_y_ft"][0]))
    v_off, w_off = turn_about_x(extra["v_ref_ft_s"], extra["w_ref_ft_s"], angle)
    at = {name: values[::stride] for name, values in steps.items()}
    history = pd.DataFrame(
        {
            "t_s": np.arange(at["p_rad_s"].size) * stride * STEP_S,
            "h_ft": at["h_ft"],
            "v_ft_s": extra["v_ft_s"],
            "mach": extra["mach"],
            "q_psf": at["q_psf"],
            "p_rad_s": at["p_rad_s"],
            "p_cr_rad_s": at["p_cr_rad_s"],
            "lambda": at["p_rad_s"] / at["p_cr_rad_s"],
            "alpha_t_rad": np.arctan2(w_off, extra["u_ref_ft_s"]),
            "beta_t_rad": np.arcsin(v_off / extra["speed_ref_ft_s"]),
            "g_n": at["g_n"],
        }
    )
    return history, outcome_table(one, figures).iloc[0]


@dataclass(frozen=True)
class JSBSimModel:
    """JSBSim, the open-source flight-dynamics engine, as a RollModel (tolerance.models.registry)."""

    name: str = "jsbsim"
    label: str = "JSBSim"
    cost: float = 10_000.0
    bench_size: int = 4
    bench_unit: str = "runs"
    represents: tuple[str, ...] = EVERY_FIELD
    own_workers: bool = True  # one process per core (jobs): a campaign calls it in its own process

    def outcomes(self, batch: Batch, flight: FlightConditions | None = None, ids: np.ndarray | None = None) -> pd.DataFrame:
        return outcomes(batch, flight, ids)

    def simulate(self, batch: Batch, index: int = 0) -> tuple[pd.DataFrame, pd.Series]:
        return simulate(batch, index)


MODEL = JSBSimModel()
