"""Figures computed from others (ratios and differences the docs quote): recomputed whenever the
script runs."""

from __future__ import annotations

import math
from .figure import Figure, derived


def _models(v: dict) -> dict[str, float]:
    six = lambda p, m="sixdof", s="": v[f"critical-{p}-{m}{s}"]["value"]  # noqa: E731
    pi = [abs(v[f"critical-in-linear-p{p}"]["value"] / v[f"critical-in-sixdof-p{p}"]["value"] - 1) for p in (5, 20, 30)]
    return {"linear_in": six("in", "linear") / six("in") - 1, "linear_out": six("out", "linear") / six("out") - 1,
            "analytical_in": six("in", "analytical") / six("in") - 1, "analytical_out": six("out", "analytical") / six("out") - 1,
            "linear_pi_max": max(pi),
            **{f"linear_p{p}": v[f"critical-in-linear-p{p}"]["value"] / v[f"critical-in-sixdof-p{p}"]["value"] - 1 for p in (5, 20, 30)}}  # fmt: skip


MODELS = tuple(f"critical-{p}-{m}" for p in ("in", "out") for m in ("analytical", "linear", "sixdof")) + tuple(
    f"critical-in-{m}-p{p}" for p in (5, 20, 30) for m in ("linear", "sixdof"))  # fmt: skip

JSBSIM_CASES = ("cn0-1e-4", "cn0-6e-4", "cm0-1e-3")
JSBSIM_PAIRS = tuple(f"simulate-{m}-{c}{e}" for c in JSBSIM_CASES for e in ("", "-us1976") for m in ("sixdof", "jsbsim"))


def _jsbsim(v: dict) -> dict[str, float]:
    return {f"{c}{e}": abs(v[f"simulate-jsbsim-{c}{e}"]["p_max_q"] / v[f"simulate-sixdof-{c}{e}"]["p_max_q"] - 1)
            for c in JSBSIM_CASES for e in ("", "-us1976")}  # fmt: skip


SEEDS = tuple(f"tight-importance-seed{seed}" for seed in range(1, 13))


def _seeds(v: dict) -> dict[str, float]:
    p = [v[s]["p"] for s in SEEDS]
    mean = sum(p) / len(p)
    return {"mean": mean, "sd": math.sqrt(sum((x - mean) ** 2 for x in p) / (len(p) - 1)), "min": min(p), "max": max(p),
            "cv_min": min(v[s]["cv"] for s in SEEDS), "cv_max": max(v[s]["cv"] for s in SEEDS),
            "runs_min": min(v[s]["model_runs"] for s in SEEDS), "runs_max": max(v[s]["model_runs"] for s in SEEDS)}  # fmt: skip


DERIVED_FIGURES: list[Figure] = [
    derived("compare-seeds", "linear (importance sampling, seeds 1-12)", SEEDS, _seeds),
    derived("compare-jsbsim", "jsbsim against sixdof (p at max q)", JSBSIM_PAIRS, _jsbsim),
    derived("compare-models", "analytical, linear and sixdof (critical searches)", MODELS, _models),
    derived("compare-baseline", "analytical (screen only) against the sixdof truth", ("baseline", "baseline-analytical"),
            lambda v: {"analytical_over_truth": v["baseline-analytical"]["p"] / v["baseline"]["truth_p"]}),  # fmt: skip
    derived("compare-allocation", "linear (plain Monte Carlo at s* and 1.15 s*)", ("allocate-check", "allocate-check-looser"),
            lambda v: {"ratio": (r := v["allocate-check-looser"]["p"] / v["allocate-check"]["p"]), "slope": math.log(r) / math.log(1.15)}),
    derived("compare-tight-importance", "linear (importance sampling) against plain Monte Carlo of the same model",
            ("tight-importance",), lambda v: {"plain_runs": (1 - (p := v["tight-importance"]["p"])) / (p * v["tight-importance"]["cv"] ** 2)}),  # fmt: skip
]
