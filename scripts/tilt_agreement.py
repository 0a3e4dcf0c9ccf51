"""Print the table of docs/linear-model.md, "Principal-axis tilt and unequal transverse inertias":
the critical in-plane C_n0 and out-of-plane C_m0 of the reference vehicle with a product of
inertia (+-0.5 %, +-0.1 % of the pitch inertia I) or a yaw inertia 2 % above or below I, by the
linear model, the analytical program and the 6-DOF (tolerance.critical, as `tolerance critical`
finds them). With --damping, the table of docs/physics.md, "Where the quasi-steady program and
the 6-DOF part ways": in plane, products of +-0.5 % of I, the 6-DOF and the analytical program at
the reference pitch damping and at C_mq = -10.

    python scripts/tilt_agreement.py [--damping] [configs/reference-1969.yaml]
"""

import sys

from tolerance.critical import critical_asymmetry
from tolerance.models import evaluator
from tolerance.specs import VehicleConfig, load

MODELS = ("linear", "analytical", "sixdof")
HEAVY_DAMPING = "aero.table.0.cmq_per_rad=-10.0"  # the angular motion settles on its trim within a fraction of a second
args = [a for a in sys.argv[1:] if a != "--damping"]
path = args[0] if args else "configs/reference-1969.yaml"
inertia = load(VehicleConfig, path).mass.pitch_inertia_slug_ft2


def products(shares):
    return {f"{name} = {100 * share:+.1f} % of I": [f"{field}={share * inertia!r}"]
            for field, name in (("mass.product_xz_slug_ft2", "I_xz"), ("mass.product_xy_slug_ft2", "I_xy")) for share in shares}


def critical(sets, plane, model):
    config = load(VehicleConfig, path, sets)
    return critical_asymmetry(config, plane, evaluator(model, config)).simulated


if "--damping" in sys.argv[1:]:
    print("| case (in plane) | 6-DOF | analytical | 6-DOF, C_mq = −10 | analytical, C_mq = −10 |")
    print("|---|---|---|---|---|")
    base = {}
    for label, sets in {"none": [], **products((0.005, -0.005))}.items():
        cells = []
        for extra in ([], [HEAVY_DAMPING]):
            for model in ("sixdof", "analytical"):
                value = critical(sets + extra, "in", model)
                base.setdefault((model, bool(extra)), value)
                change = "" if label == "none" else f" ({100 * (value / base[model, bool(extra)] - 1):+.1f} %)"
                cells.append(f"{value:.4e}{change}")
        print(f"| {label} | " + " | ".join(cells) + " |", flush=True)
    sys.exit(0)

cases = {"none": [], **products((0.005, -0.005, 0.001, -0.001))}
for share in (0.02, -0.02):
    cases[f"I_z = I {100 * share:+.0f} %"] = [f"mass.yaw_inertia_slug_ft2={(1 + share) * inertia!r}"]

print("| case | plane | " + " | ".join(MODELS) + " | linear / 6-DOF | analytical / 6-DOF |")
print("|---|---|" + "---|" * (len(MODELS) + 2))
for label, sets in cases.items():
    for plane in ("in", "out"):
        found = {m: critical(sets, plane, m) for m in MODELS}
        cells = " | ".join(f"{found[m]:.4e}" for m in MODELS)
        print(f"| {label} | {plane} | {cells} | {found['linear'] / found['sixdof']:.3f} | "
              f"{found['analytical'] / found['sixdof']:.3f} |", flush=True)
