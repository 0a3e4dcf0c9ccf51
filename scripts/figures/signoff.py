"""The README's sign-off walkthrough: the drawing read as limits, screened by the linear model and
answered at the 6-DOF's fidelity with `truth_samples: auto` (run, allocate, sensitivity, and
importance sampling of the 6-DOF for a threshold far below 1/max_truth_samples). Minutes each
on two cores: recorded once (`--only signoff`), checked against the record."""

from __future__ import annotations

from .campaigns import BASELINE, TRIM_AND_OFFSET, campaign, command_json
from .figure import EXPENSIVE, QUICK, Figure, Step, grab

DRAWING = "configs/drawing-as-limits.yaml"
SIXDOF = "--set models.screen=linear --set models.truth=sixdof --set models.truth_samples=auto"
SIGNOFF = "signoff"
LOOSEST = ("--set tolerances.asymmetry.cn0.std=9.5786e-05 --set tolerances.asymmetry.cm0.std=9.5786e-05 "
           "--set tolerances.asymmetry.cg_offset.radius.scale=1.67087e-3")  # fmt: skip
TRUTH_IMPORTANCE = ("--set models.screen=linear --set models.truth=sixdof --set method=importance --set importance.model=truth "
                    "--set gate.max_lockin_probability=1e-5 --set importance.runs_per_level=2048 --set importance.max_levels=30 "
                    "--set importance.final_runs=16384")  # fmt: skip
GROUPS = (SIGNOFF, EXPENSIVE)


def _refused(run) -> dict[str, float]:
    return {"truth_runs": grab(run.json()["error"], r"auto needs ([\d,]+) truth runs")}

SIGNOFF_FIGURES: list[Figure] = [
    campaign("drawing-signoff", "linear screen, sixdof truth (truth_samples: auto)", DRAWING, f"{SIXDOF} --jobs 2", groups=GROUPS),
    campaign("baseline-signoff", "linear screen, sixdof truth (truth_samples: auto)", BASELINE,
             "--set models.truth_samples=auto --jobs 2", groups=GROUPS),  # fmt: skip
    command_json("drawing-signoff-allocate", "linear screen (importance sampling), confirmed by sixdof truth (auto)",
                 f"tolerance allocate {DRAWING} {SIXDOF} --target 1e-3 {TRIM_AND_OFFSET} --jobs 2 --out runs/drawing-as-limits-allocation --json",
                 GROUPS),  # fmt: skip
    command_json("baseline-signoff-allocate", "linear screen (importance sampling), confirmed by sixdof truth (auto)",
                 f"tolerance allocate {BASELINE} --target 1e-3 --jobs 2 --json", GROUPS),
    command_json("drawing-signoff-sensitivity", "linear screen (importance sampling), the halved offset confirmed by sixdof truth (auto)",
                 f"tolerance sensitivity {DRAWING} {SIXDOF} {LOOSEST} --set method=importance --jobs 2 --json", GROUPS),  # fmt: skip
    Figure("drawing-signoff-1e-5", "sixdof (the truth runs `auto` would need; refused)",
           (Step(f"tolerance validate {DRAWING} {SIXDOF} --set gate.max_lockin_probability=1e-5 --json", shown=False, codes=(2,)),),
           _refused, (QUICK,)),  # fmt: skip
    campaign("drawing-importance-truth", "sixdof (importance sampling of the truth, linear-screened levels)", DRAWING,
             TRUTH_IMPORTANCE, gate=False, groups=GROUPS),  # fmt: skip (its gate refuses it: too few effective events)
]
