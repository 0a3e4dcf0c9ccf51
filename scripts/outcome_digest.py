"""A digest of every model's outcome tables on fixed batches: two checkouts that print the same
digests compute the same outcomes to the bit. Used to show that a new term at its default
(e.g. the roll torque C_l0 = 0) changes nothing:

    PYTHONPATH=/path/to/old python scripts/outcome_digest.py > old.txt
    PYTHONPATH=/path/to/new python scripts/outcome_digest.py > new.txt
    diff old.txt new.txt

Batches: the reference vehicle's asymmetries and roll rates on its one trajectory (the stored
paths), the same with tilted principal axes and two masses (two trajectories, the stored
paths' tilted blocks), the Mach-table vehicle with dispersed entry speed and C_m_alpha (the
fused paths), a few 6-DOF runs and, when JSBSim is installed, one JSBSim run.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

import tolerance
from tolerance.models import get_model
from tolerance.models.batch import make_batch
from tolerance.specs.loading import SpecError, load
from tolerance.specs.vehicle import VehicleConfig

CONFIGS = Path(tolerance.__file__).resolve().parents[1] / "configs"  # the checkout's own


def spread_columns(n: int) -> tuple[dict, dict]:
    """n vehicles' columns (seed 22): the asymmetries and entry roll rate alone (one shared
    trajectory), and the same with the entry speed and C_m_alpha spread (a trajectory each)."""
    rng = np.random.default_rng(22)
    asymmetries = {"asymmetry.cn0": rng.normal(2e-4, 2e-4, n), "asymmetry.cm0": rng.normal(0.0, 1e-4, n),
                   "asymmetry.cg_offset_y_ft": rng.normal(0.0, 0.002, n), "asymmetry.cg_offset_z_ft": rng.normal(0.0, 0.002, n),
                   "entry.roll_rate_rad_s": rng.uniform(8.0, 18.0, n)}  # fmt: skip
    return asymmetries, {**asymmetries, "entry.velocity_ft_s": rng.normal(19500.0, 50.0, n), "aero.scale.cma": rng.normal(1.0, 0.05, n)}


def batches(n: int) -> dict[str, object]:
    asymmetries, spread = spread_columns(n)
    reference = load(VehicleConfig, CONFIGS / "reference-1969.yaml")
    mach = load(VehicleConfig, CONFIGS / "reference-1969-mach.yaml")
    rng = np.random.default_rng(23)
    tilted = {**asymmetries, "asymmetry.principal_axis_tilt_y_rad": rng.normal(0.0, 0.004, n) * (rng.random(n) < 0.5),
              "asymmetry.principal_axis_tilt_z_rad": rng.normal(0.0, 0.004, n),
              "mass.mass_slug": reference.mass.mass_slug * np.where(rng.random(n) < 0.5, 1.0, 1.01)}  # fmt: skip
    return {"stored": make_batch(reference, asymmetries), "tilted": make_batch(reference, tilted), "fused": make_batch(mach, spread)}


def digest(table) -> str:
    h = hashlib.sha256()
    for column in sorted(table.columns):
        values = table[column].to_numpy()
        h.update(column.encode())
        h.update(values.astype(str).tobytes() if values.dtype == object else np.ascontiguousarray(values).tobytes())
    return h.hexdigest()[:16]


def main() -> None:
    made = batches(300)
    for name in ("analytical", "linear"):
        for path, batch in made.items():
            print(f"{name:10s} {path:6s} {digest(get_model(name).outcomes(batch))}")
    print(f"{'sixdof':10s} {'few':6s} {digest(get_model('sixdof').outcomes(made['fused'].take(np.arange(3))))}")
    try:
        jsbsim = get_model("jsbsim")
    except SpecError:
        return
    print(f"{'jsbsim':10s} {'one':6s} {digest(jsbsim.outcomes(made['stored'].take(np.arange(1))))}")


if __name__ == "__main__":
    main()
