"""The JSBSim run of one vehicle: its aircraft file (tolerance.models.jsbsim.aircraft) loaded
from a temporary directory, the entry as initial conditions, Adams-Bashforth 4 at STEP_S for
every state, and the properties the classifier needs recorded at every step."""

from __future__ import annotations

import tempfile
from pathlib import Path

import jsbsim
import numpy as np

from tolerance.models.jsbsim.aircraft import NAME
from tolerance.physics.sixdof_state import QUATERNION, S_P, S_Q, S_R, S_Z, VELOCITY
from tolerance.specs.loading import SpecError

STEP_S = 0.001
ADAMS_BASHFORTH_4 = 5  # JSBSim's eAdamsBashforth4 (FGPropagate.h)
INTEGRATORS = ("rate/rotational", "rate/translational", "position/rotational", "position/translational")
GRAVITY_INVERSE_SQUARE = 0  # simulation/gravity-model: GM / r^2, no J2
# Recorded every step: what the classifier folds (p, and p_cr and g_N from q, C_m_alpha, forces).
STEP_PROPERTIES = {
    "p_rad_s": "velocities/p-rad_sec",
    "q_psf": "tolerance/qbar-psf",
    "cma": "tolerance/cma",
    "fy_lb": "forces/fby-aero-lbs",
    "fz_lb": "forces/fbz-aero-lbs",
    "h_ft": "position/h-sl-ft",
}
# Recorded every `stride` steps for a history table: c.g. speed, Mach and the velocity at the
# reference point (for the incidences).
HISTORY_PROPERTIES = {
    "v_ft_s": "velocities/vt-fps",
    "mach": "tolerance/mach",
    "u_ref_ft_s": "tolerance/u-fps",
    "v_ref_ft_s": "tolerance/v-fps",
    "w_ref_ft_s": "tolerance/w-fps",
    "speed_ref_ft_s": "tolerance/vt-fps",
}


def body_to_local(state: np.ndarray) -> np.ndarray:
    """The body-to-local rotation (3, 3) of a 6-DOF state's unit quaternion (scalar first)."""
    e0, e1, e2, e3 = state[QUATERNION] / np.linalg.norm(state[QUATERNION])
    return np.array([
        [1 - 2 * (e2 * e2 + e3 * e3), 2 * (e1 * e2 - e0 * e3), 2 * (e1 * e3 + e0 * e2)],
        [2 * (e1 * e2 + e0 * e3), 1 - 2 * (e1 * e1 + e3 * e3), 2 * (e2 * e3 - e0 * e1)],
        [2 * (e1 * e3 - e0 * e2), 2 * (e2 * e3 + e0 * e1), 1 - 2 * (e1 * e1 + e2 * e2)],
    ])  # fmt: skip


def initial_conditions(state: np.ndarray) -> dict[str, float]:
    """JSBSim ic/ properties of a 6-DOF entry state (13,) (tolerance.physics.sixdof.initial_state):
    the local frame x downrange, y right, z down is JSBSim's north-east-down at latitude and
    longitude 0, heading north; the attitude as 3-2-1 Euler angles, the c.g. velocity in body axes."""
    rotation = body_to_local(state)
    u, v, w = rotation.T @ state[VELOCITY]
    return {
        "ic/lat-gc-rad": 0.0,
        "ic/long-gc-rad": 0.0,
        "ic/h-sl-ft": float(-state[S_Z]),
        "ic/psi-true-rad": float(np.arctan2(rotation[1, 0], rotation[0, 0])),
        "ic/theta-rad": float(np.arcsin(np.clip(-rotation[2, 0], -1.0, 1.0))),
        "ic/phi-rad": float(np.arctan2(rotation[2, 1], rotation[2, 2])),
        "ic/u-fps": float(u),
        "ic/v-fps": float(v),
        "ic/w-fps": float(w),
        "ic/p-rad_sec": float(state[S_P]),
        "ic/q-rad_sec": float(state[S_Q]),
        "ic/r-rad_sec": float(state[S_R]),
    }


def start(xml: str, ic: dict[str, float]) -> jsbsim.FGFDMExec:
    """JSBSim with the aircraft `xml` loaded, set to the initial conditions `ic` (run_ic done:
    its properties, forces and accelerations are those of the entry state)."""
    with tempfile.TemporaryDirectory(prefix="tolerance-jsbsim-") as root:
        folder = Path(root, "aircraft", NAME)
        folder.mkdir(parents=True)
        (folder / f"{NAME}.xml").write_text(xml)
        jsbsim.FGJSBBase().debug_lvl = 0  # no banner or loading messages on stdout
        fdm = jsbsim.FGFDMExec(root, None)
        if not fdm.load_model(NAME):
            raise SpecError("JSBSim could not load the aircraft written for the vehicle (tolerance.models.jsbsim.aircraft)")
    for name, value in ic.items():
        fdm[name] = value
    fdm.set_dt(STEP_S)
    for name in INTEGRATORS:
        fdm[f"simulation/integrator/{name}"] = ADAMS_BASHFORTH_4
    fdm["simulation/gravity-model"] = GRAVITY_INVERSE_SQUARE
    fdm.run_ic()
    return fdm


def fly(xml: str, ic: dict[str, float], max_time_s: float, end_altitude_ft: float,
        stride: int = 0) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:  # fmt: skip
    """Run the aircraft `xml` from `ic` until the altitude falls to end_altitude_ft or max_time_s.

    Returns (steps, history): STEP_PROPERTIES at every step k = 0..last (t = k STEP_S; a step
    that would end at or below the end altitude is not kept, as in the 6-DOF), and with
    stride > 0 HISTORY_PROPERTIES every stride-th step (else empty)."""
    n_max = int(np.floor(max_time_s / STEP_S + 1e-9))
    fdm = start(xml, ic)
    manager = fdm.get_property_manager()
    nodes = [manager.get_node(p) for p in STEP_PROPERTIES.values()]
    extra = [manager.get_node(p) for p in HISTORY_PROPERTIES.values()] if stride > 0 else []
    altitude = list(STEP_PROPERTIES).index("h_ft")
    steps = np.empty((n_max + 1, len(nodes)))
    history = np.empty((n_max // max(stride, 1) + 1, len(extra)))
    last = 0
    for k in range(n_max + 1):
        if k > 0:
            fdm.run()
        row = [node.get_double_value() for node in nodes]
        if k > 0 and row[altitude] <= end_altitude_ft:
            break
        steps[k], last = row, k
        if extra and k % stride == 0:
            history[k // stride] = [node.get_double_value() for node in extra]
    kept = {name: history[: last // stride + 1, j] for j, name in enumerate(HISTORY_PROPERTIES)} if extra else {}
    return {name: steps[: last + 1, j] for j, name in enumerate(STEP_PROPERTIES)}, kept
