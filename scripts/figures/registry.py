"""Every figure README.md and docs/*.md quote, by id: the commands that produce it and how its
values are read. Campaign figures are in `campaigns.py`, timings in `speed.py`."""

from __future__ import annotations

from .campaigns import CAMPAIGNS
from .derived import DERIVED_FIGURES
from .design import DESIGN_FIGURES
from .figure import EXPENSIVE, JSBSIM, QUICK, Figure, Step, grab
from .speed import SPEED_FIGURES

REFERENCE = "configs/reference-1969.yaml"
US76 = "--set 'atmosphere={model: us1976}' --set 'earth={model: spherical}'"


def critical(plane: str, model: str, extra: str = "", *, name: str = "", groups: tuple[str, ...] = ()) -> Figure:
    """The critical asymmetry of one model (`tolerance critical --json`)."""
    command = f"tolerance critical {REFERENCE} --plane {plane} --model {model} {extra} --json".replace("  ", " ")

    def values(run):
        out = run.json()
        return {"value": out["simulated"], "criterion": out["criterion"], "runs": out["runs"]}

    return Figure(f"critical-{plane}-{model}{name}", model, (Step(command, shown=False),), values, groups)


def simulate(model: str, sets: str, name: str, *, groups: tuple[str, ...] = ()) -> Figure:
    """One vehicle's figures (`tolerance simulate --json`)."""
    command = f"tolerance simulate {REFERENCE} --model {model} {sets} --json"

    def values(run):
        out = run.json()
        return {"p_max_q": out["p_max_q_rad_s"], "delta_p": out["delta_p_max_q_rad_s"], "g": out["max_load_factor_g"]}

    return Figure(f"simulate-{model}-{name}", model, (Step(command, shown=False),), values, groups)


def _critical_console(run):
    text = run.outputs[0]
    return {"value": grab(text, r"\(analytical\): (\S+)"), "criterion": grab(text, r"max q\): (\S+)"),
            "runs": grab(text, r"(\d+) runs"), "criterion_vs_value": grab(text, r"\(([+\-]\S+) %\)") / 100}  # fmt: skip


def _script(name: str, command: str, model: str, groups: tuple[str, ...] = ()) -> Figure:
    return Figure(name, model, (Step(command),), lambda run: {}, groups, quoted="stdout")


# The jsbsim.md agreement cases: (name, --set of the case)
CASES = {"cn0-1e-4": "--set asymmetry.cn0=0.0001", "cn0-6e-4": "--set asymmetry.cn0=0.0006",
         "cm0-1e-3": "--set asymmetry.cn0=0 --set asymmetry.cm0=-0.001"}  # fmt: skip

FIGURES: list[Figure] = [
    Figure("critical-console", "analytical", (Step(f"tolerance critical {REFERENCE} --plane in"),), _critical_console,
           (QUICK,), quoted="console"),  # fmt: skip
    *(critical(plane, model) for plane in ("in", "out") for model in ("analytical", "linear", "sixdof")),
    *(critical("in", model, f"--set entry.roll_rate_rad_s={p}", name=f"-p{p}") for p in (5, 20, 30) for model in ("linear", "sixdof")),
    critical("in", "analytical", US76, name="-us1976"),
    critical("in", "sixdof", US76, name="-us1976"),
    *(critical(plane, "jsbsim", US76, name="-us1976", groups=(JSBSIM, EXPENSIVE)) for plane in ("in", "out")),
    *(critical(plane, "sixdof", US76, name="-us1976") for plane in ("out",)),
    *(simulate("sixdof", sets, name, groups=(QUICK,) if name == "cn0-1e-4" else ()) for name, sets in CASES.items()),
    *(simulate("sixdof", f"{sets} {US76}", f"{name}-us1976") for name, sets in CASES.items()),
    *(simulate("jsbsim", sets, name, groups=(JSBSIM,)) for name, sets in CASES.items()),
    *(simulate("jsbsim", f"{sets} {US76}", f"{name}-us1976", groups=(JSBSIM,)) for name, sets in CASES.items()),
    _script("paper-table", "python scripts/paper_table.py", "analytical"),
    _script("model-table", "python scripts/model_table.py", "analytical and sixdof"),
    _script("tilt-agreement", "python scripts/tilt_agreement.py", "linear, analytical and sixdof", (EXPENSIVE,)),
    _script("tilt-damping", "python scripts/tilt_agreement.py --damping", "analytical and sixdof", (EXPENSIVE,)),
    _script("coverage-table", "python -m tests.unit.test_multifidelity", "synthetic screen and truth (no roll model)"),
    _script("fault-table", "python scripts/fault_table.py", "analytical (small campaigns)", (EXPENSIVE,)),
    *CAMPAIGNS,
    *DESIGN_FIGURES,
    *SPEED_FIGURES,
    *DERIVED_FIGURES,
]
BY_ID = {figure.id: figure for figure in FIGURES}
assert len(BY_ID) == len(FIGURES), "figure ids must be unique"
