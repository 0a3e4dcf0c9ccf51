"""How far a change of the kernels moves the outcomes: the outcome tables of `tolerance bench`'s
full-tolerance batch (every vehicle its own trajectory) for the analytical and linear models,
saved from one version of the code and compared with another's (docs/batched-kernels.md, "The
point-mass step").

    python scripts/outcome_diff.py save before.npz      # in the old checkout
    python scripts/outcome_diff.py save after.npz       # in the new one
    python scripts/outcome_diff.py compare before.npz after.npz
"""

from __future__ import annotations

import argparse

import numpy as np


def save(path: str, n: int) -> None:
    from tolerance.bench import _full_tolerances
    from tolerance.models import get_model
    from tolerance.models.batch import make_batch
    from tolerance.specs import VehicleConfig, load

    config = load(VehicleConfig, "configs/reference-1969.yaml", [])
    batch = make_batch(config, _full_tolerances(config, n, 1))
    out = {}
    for model in ("analytical", "linear"):
        table = get_model(model).outcomes(batch)
        for name in table:
            column = np.asarray(table[name])
            out[f"{model}.{name}"] = column.astype(str) if column.dtype == object else column
    np.savez(path, **out)


def compare(before: str, after: str) -> None:
    a, b = np.load(before), np.load(after)
    print("| column | vehicles changed | largest relative change | 99th percentile |")
    print("|---|---|---|---|")
    for name in a.files:
        x, y = a[name], b[name]
        if x.dtype == bool or x.dtype.kind not in "fi":
            print(f"| {name} | {np.sum(x != y)} of {x.size} (categorical) | | |")
            continue
        x, y = x.astype(float), y.astype(float)
        both = np.isfinite(x) & np.isfinite(y) & (x != 0.0)
        rel = np.abs(y[both] / x[both] - 1.0) if both.any() else np.zeros(1)
        changed = np.sum(~((x == y) | (np.isnan(x) & np.isnan(y))))
        print(f"| {name} | {changed} of {x.size} | {rel.max():.2e} | {np.percentile(rel, 99):.2e} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    s = sub.add_parser("save")
    s.add_argument("path")
    s.add_argument("--vehicles", type=int, default=8192)
    c = sub.add_parser("compare")
    c.add_argument("before")
    c.add_argument("after")
    args = parser.parse_args()
    if args.command == "save":
        save(args.path, args.vehicles)
    else:
        compare(args.before, args.after)


if __name__ == "__main__":
    main()
