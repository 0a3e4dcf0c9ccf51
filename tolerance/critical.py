"""Critical asymmetries: the smallest trim moment that holds the roll at or ahead of resonance
through max q, found by bisection on the roll class, beside the closed-form criteria.

In plane: C_m0 = 0 (offset frame), the smallest C_n0 that holds the roll (persistent lock-in
at the boundary; supercritical roll-up further on). Out of plane: C_n0 = 0, the smallest |C_m0|
whose roll-up stays ahead of p_cr through max q without the rapid roll-down; C_m0 < 0 for
p_i > 0 (the mirror image for p_i < 0).
Both are in the frame of the c.g. offset (offset along +Y); a config with an offset in Z is
searched along the rotated axes and the coefficients are reported in that frame.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from tolerance.models.batch import Batch, atmosphere_of, flight_conditions, make_batch
from tolerance.physics import criteria
from tolerance.physics.classify import is_held
from tolerance.physics.offset_frame import turn_about_x
from tolerance.specs.loading import SpecError
from tolerance.specs.vehicle import VehicleConfig
from tolerance.units import RAD_PER_DEG

Evaluate = Callable[[Batch], pd.DataFrame]
GRID = 24  # candidates per refinement round, run as one batch


@dataclass(frozen=True)
class Critical:
    plane: str
    coefficient: str
    simulated: float
    criterion: float
    roll_class: str
    bracket: tuple[float, float]
    runs: int


def _offset_frame(config: VehicleConfig) -> tuple[float, float]:
    """(|c.g. offset|, its angle from +Y toward +Z)."""
    a = config.asymmetry
    offset = float(np.hypot(a.cg_offset_y_ft, a.cg_offset_z_ft))
    if offset == 0.0:
        raise SpecError("`asymmetry.cg_offset_y_ft`/`cg_offset_z_ft`: a critical asymmetry needs a nonzero c.g. offset")
    return offset, float(np.arctan2(a.cg_offset_z_ft, a.cg_offset_y_ft))


def _spin(config: VehicleConfig) -> float:
    """The sign of the initial roll rate (+1 for none): the out-of-plane branch mirrors with it."""
    return float(np.sign(config.entry.roll_rate_rad_s)) or 1.0


def _body_moments(angle: float, cm0_offset: np.ndarray, cn0_offset: np.ndarray) -> dict[str, np.ndarray]:
    """Trim moments in body axes from those in the offset frame (the inverse rotation)."""
    cm0, cn0 = turn_about_x(cm0_offset, cn0_offset, -angle)
    return {"asymmetry.cm0": cm0, "asymmetry.cn0": cn0}


def criterion_at_max_q(config: VehicleConfig) -> dict[str, float]:
    """Eqs. 31 and 36 (with 12, 11, 37) evaluated with the coefficients and scale height at max q."""
    batch = make_batch(config)
    flight = flight_conditions(batch)
    i = int(flight.max_q_index()[0])
    offset, _ = _offset_frame(config)
    m = config.mass
    at = {name: float(getattr(flight, name)[0, i]) for name in ("ca", "cna", "cma", "cmq", "h_ft")}
    eta = float(np.asarray(atmosphere_of(batch, np.array([0])).inverse_scale_height(np.array(at["h_ft"]))).reshape(-1)[0])
    gamma = config.entry.flight_path_angle_deg * RAD_PER_DEG
    transverse = 0.5 * (m.pitch_inertia_slug_ft2 + (m.yaw_inertia_slug_ft2 or m.pitch_inertia_slug_ft2))  # as p_cr takes it
    xi = criteria.lag_coefficient(at["cna"], at["cmq"], m.mass_slug, m.reference_length_ft, transverse, m.roll_inertia_slug_ft2)
    beta0 = criteria.in_plane_critical_product(xi, eta, gamma, at["cna"]) / offset
    alpha0 = criteria.out_of_plane_critical_product(xi, eta, gamma, at["cna"]) / offset
    spin = _spin(config)
    d = m.reference_length_ft
    return {
        "cn0": float(criteria.cn0_from_beta0(beta0, at["ca"], offset, at["cma"], d)),
        "cm0": float(spin * criteria.cm0_from_alpha0(alpha0, at["cma"])),
        "xi": float(xi),
        "eta_per_ft": eta,
        "t_max_q_s": i * flight.step_s,
        **{f"{k}_max_q": v for k, v in at.items()},
    }


def critical_asymmetry(config: VehicleConfig, plane: str, evaluate: Evaluate, rel_tol: float = 1e-4) -> Critical:
    """Search along the plane's coefficient until the held/not-held bracket is narrower than
    rel_tol of its upper end. `evaluate` runs a batch and returns its outcome table."""
    if plane not in ("in", "out"):
        raise SpecError(f"plane must be 'in' or 'out', got {plane!r}")
    offset, angle = _offset_frame(config)
    closed_form = criterion_at_max_q(config)
    spin = _spin(config)
    if plane == "in":  # from beta_0 = 0 at max q: no in-plane drive
        coefficient, lo = "cn0", closed_form["ca_max_q"] * offset / config.mass.reference_length_ft

        def moments(x):
            return _body_moments(angle, np.zeros_like(x), x)
    else:
        coefficient, lo = "cm0", 0.0

        def moments(x):
            return _body_moments(angle, -spin * x, np.zeros_like(x))

    runs = 0

    def held(x: np.ndarray) -> tuple[np.ndarray, pd.DataFrame]:
        nonlocal runs
        runs += x.size
        table = evaluate(make_batch(config, moments(x)))
        return is_held(table["roll_class"].cat.codes.to_numpy()), table

    step = max(abs(closed_form[coefficient]), 1e-5)
    hi = lo + step
    while not held(np.array([hi]))[0][0]:
        lo, hi = hi, hi + 2.0 * (hi - lo)
        if hi > 1.0:
            raise SpecError(f"no {coefficient} up to 1.0 holds the roll at resonance ({plane} plane)")
    if held(np.array([lo]))[0][0]:
        raise SpecError(f"the {plane}-plane search starts held at {coefficient} = {lo}: no critical value")
    while hi - lo > rel_tol * abs(hi):
        x = np.linspace(lo, hi, GRID + 2)[1:-1]
        ok, _ = held(x)
        first = int(np.argmax(ok)) if ok.any() else GRID
        lo, hi = (x[first - 1] if first > 0 else lo), (x[first] if first < GRID else hi)
    _, table = held(np.array([hi]))
    sign = -spin if plane == "out" else 1.0
    return Critical(
        plane=plane,
        coefficient=coefficient,
        simulated=float(sign * hi),
        criterion=closed_form[coefficient],
        roll_class=str(table["roll_class"].iloc[0]),
        bracket=(float(sign * lo), float(sign * hi)),
        runs=runs,
    )
