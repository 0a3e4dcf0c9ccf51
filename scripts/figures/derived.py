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
            "linear_pi_max": max(pi), "sixdof_over_analytical_in": six("in") / six("in", "analytical") - 1,
            "sixdof_over_analytical_out": six("out") / six("out", "analytical") - 1,
            **{f"linear_p{p}": v[f"critical-in-linear-p{p}"]["value"] / v[f"critical-in-sixdof-p{p}"]["value"] - 1 for p in (5, 20, 30)}}  # fmt: skip


MODELS = tuple(f"critical-{p}-{m}" for p in ("in", "out") for m in ("analytical", "linear", "sixdof")) + tuple(
    f"critical-in-{m}-p{p}" for p in (5, 20, 30) for m in ("linear", "sixdof"))  # fmt: skip

JSBSIM_CASES = ("cn0-1e-4", "cn0-6e-4", "cm0-1e-3")
JSBSIM_PAIRS = tuple(f"simulate-{m}-{c}{e}" for c in JSBSIM_CASES for e in ("", "-us1976") for m in ("sixdof", "jsbsim"))


def _jsbsim(v: dict) -> dict[str, float]:
    return {f"{c}{e}": abs(v[f"simulate-jsbsim-{c}{e}"]["p_max_q"] / v[f"simulate-sixdof-{c}{e}"]["p_max_q"] - 1)
            for c in JSBSIM_CASES for e in ("", "-us1976")}  # fmt: skip


SIXDOF_PAIRS = tuple(f"simulate-{m}-{c}" for c in JSBSIM_CASES for m in ("analytical", "sixdof"))


LINEAR_PAIRS = tuple(f"simulate-{m}-{c}" for c in JSBSIM_CASES for m in ("linear", "sixdof")) + ("critical-out-linear-p10", "critical-out-sixdof-p10")


def _linear_sixdof(v: dict) -> dict[str, float]:
    """The linear model against the 6-DOF: p at max q over the three cases, and the out-of-plane
    critical value at p_i = 10 rad/s."""
    ratio = lambda c: abs(v[f"simulate-linear-{c}"]["p_max_q"] / v[f"simulate-sixdof-{c}"]["p_max_q"] - 1)  # noqa: E731
    return {"p_max_q": max(ratio(c) for c in JSBSIM_CASES),
            "out_p10": v["critical-out-linear-p10"]["value"] / v["critical-out-sixdof-p10"]["value"] - 1}  # fmt: skip


def _sixdof_analytical(v: dict) -> dict[str, float]:
    """The 6-DOF against the analytical program away from the sensitive band: the largest
    relative differences of p at max q and of the peak load factor over the three cases."""
    ratio = lambda c, k: abs(v[f"simulate-sixdof-{c}"][k] / v[f"simulate-analytical-{c}"][k] - 1)  # noqa: E731
    return {"p_max_q": max(ratio(c, "p_max_q") for c in JSBSIM_CASES), "g": max(ratio(c, "g") for c in JSBSIM_CASES),
            "out_criterion": v["critical-out-analytical"]["criterion"] / v["critical-out-analytical"]["value"] - 1}  # fmt: skip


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
    derived("compare-sixdof-analytical", "sixdof against analytical (p at max q, peak g_N)", (*SIXDOF_PAIRS, "critical-out-analytical"),
            _sixdof_analytical),  # fmt: skip
    derived("compare-linear-sixdof", "linear against sixdof (p at max q, critical out of plane at p_i = 10)", LINEAR_PAIRS, _linear_sixdof),
    derived("compare-cl0", "analytical, linear and sixdof (C_l0 alone)", tuple(f"simulate-{m}-cl0" for m in ("analytical", "linear", "sixdof")),
            lambda v: {"spread": max(x["p_max_q"] for x in v.values()) / min(x["p_max_q"] for x in v.values()) - 1}),  # fmt: skip
    derived("compare-models", "analytical, linear and sixdof (critical searches)", MODELS, _models),
    derived("compare-baseline", "analytical (screen only) against the sixdof truth", ("baseline", "baseline-analytical"),
            lambda v: {"analytical_over_truth": v["baseline-analytical"]["p"] / v["baseline"]["truth_p"]}),  # fmt: skip
    derived("compare-allocation", "linear (plain Monte Carlo at s* and 1.15 s*)", ("allocate-check", "allocate-check-looser"),
            lambda v: {"ratio": (r := v["allocate-check-looser"]["p"] / v["allocate-check"]["p"]), "slope": math.log(r) / math.log(1.15)}),
    derived("compare-tight-importance", "linear (importance sampling) against plain Monte Carlo of the same model",
            ("tight-importance",), lambda v: {"plain_runs": (1 - (p := v["tight-importance"]["p"])) / (p * v["tight-importance"]["cv"] ** 2)}),  # fmt: skip
]
