"""What the commands print for people: the text lines of each command's result (tolerance.api's
objects and dicts). `--json` prints the dicts themselves (tolerance.cli.emit)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from tolerance.campaign.design_study import Point, Study


def campaign_lines(payload: dict, campaign) -> list[str]:
    """`validate` of a campaign: its samples, models, vehicle, tolerances and gate."""
    from tolerance.specs.distributions import describe

    from tolerance.specs.budget import describe_budget
    from tolerance.specs.methods import answer_model

    models, gate = campaign.models, campaign.gate
    shown = "".join(f", set {path} = {value:g}" for path, value in campaign.set.items())
    cannot = payload.get("cannot_pass")
    return [
        f"{payload['config']}: valid campaign ({campaign.name})",
        f"  {campaign.samples:,} samples (seed {campaign.seed}, design {campaign.design}), screen {models.screen}, "
        + describe_budget(models),
        f"  vehicle: {payload['vehicle']['config']} ({payload['vehicle']['name']}){shown}",
        *([f"  the screen is blind to {', '.join(payload['screen_blind_to'])} (it does not represent them):"
           " the answer is the truth's"] if payload.get("screen_blind_to") else []),
        "  tolerances:",
        *(f"    {key}: {describe(dist)}" for key, dist in campaign.tolerances.items()),
        f"  gate: passes when the upper {100 * gate.confidence:g}% bound of P(lock-in) is below {gate.max_lockin_probability:g}"
        f" (at {answer_model(campaign)} fidelity)",
        *([f"  the gate cannot pass: {cannot}"] if cannot else []),
    ]


def simulate_lines(name: str, payload: dict, out: str | None) -> list[str]:
    return [
        f"{name} ({payload['model']}): {payload['roll_class']}",
        f"  max q at t = {payload['t_max_q_s']:.2f} s, p_cr there {payload['p_cr_max_q_rad_s']:.2f} rad/s",
        f"  roll-rate change by max q {payload['delta_p_max_q_rad_s']:+.2f} rad/s (|p|/p_cr = {payload['ratio_max_q']:.3f})",
        f"  max lateral load factor {payload['max_load_factor_g']:.2f} g",
    ] + ([f"  history written to {out}"] if out else [])


def critical_lines(model: str, found) -> list[str]:
    return [
        f"critical {found.plane}-plane {found.coefficient} ({model}): {found.simulated:.6e}"
        f" (class at the boundary: {found.roll_class}, {found.runs} runs)",
        f"closed-form criterion (coefficients at max q): {found.criterion:.6e}"
        f" ({100 * (found.criterion / found.simulated - 1):+.1f} %)",
    ]


def bench_lines(model: str, result: dict, every_model: list[tuple[str, dict]]) -> list[str]:
    lines = [f"{result['cpu']}: kernels compiled for {result['numba_cpu_name']} ({result['instruction_set']}, vectors of "
             f"{result['vector_width_doubles']} doubles)", f"{model}, roll step {result['roll_step_s']} s, {result['threads']} threads"]  # fmt: skip
    for row in result["sizes"]:
        lines.append(
            f"  {row['vehicles']:>8} vehicles: trajectory {row['trajectory_s']:.3f} s, roll {row['roll_s']:.3f} s,"
            f" {row['vehicles_per_s']:,.0f} vehicles/s ({row['roll_vehicles_per_s']:,.0f}/s without the trajectory)"
        )
    for title, figures in every_model:
        lines.append(title)
        lines += [f"  {k}: {v:,.4g}" for k, v in figures.items()]
    return lines


def run_lines(manifest: dict, out: Path, startup_s: float | None = None) -> list[str]:
    """What `run` prints: the answer, then this invocation's figures (or that it had nothing to
    do); `startup_s` the seconds before the run began (interpreter, imports), said apart."""
    lock, truth, t = manifest["lockin"], manifest["truth_lockin"], manifest["timings_s"]
    bounds = f"{100 * manifest['gate']['confidence']:g}% bounds"
    lines = [
        f"{manifest['campaign']}: {lock['n']:,} vehicles -> {out}"
        + (" (already complete: nothing to do; the report and the gate read it as it is)" if manifest.get("nothing_to_do") else ""),
        f"  P(persistent lock-in) = {lock['p_lockin']:.3g} at {lock['model']} fidelity (screen: {lock['n_lockin']:,} of"
        f" {lock['n']:,} vehicles; {bounds} {lock['ci_low']:.3g} .. {lock['ci_high']:.3g})",
    ]
    if truth is not None:
        agree = manifest["truth_agreement"]["classes"]
        lines += [
            f"  P(persistent lock-in) = {truth['p_lockin']:.3g} at {truth['model']} fidelity (truth: {truth['runs']:,} runs,"
            f" {truth['n_lockin']} locked in; {bounds} {truth['ci_low']:.3g} .. {truth['ci_high']:.3g}, {truth['method']};"
            f" worth {truth['effective_sample_size']:,.0f} plain {truth['model']} runs)",
            f"  {truth['model']} and {lock['model']} agree on the class of {100 * agree:.1f}% of the vehicles (from the truth runs)",
        ]
        if truth.get("sequential"):
            s = truth["sequential"]
            lines.insert(-1, f"  truth_samples auto: stopped at look {s['look'] + 1} of at most {len(s['looks'])}"
                             f" ({truth['runs']:,} runs; max_truth_samples {s['max_truth_samples']:,}): {s['decision']} at"
                             f" {s['threshold']:g} (the bounds spend the error across the looks)")  # fmt: skip
    if manifest.get("screen_blind_to"):
        lines += [f"  the screen ({manifest['campaign_spec']['models']['screen']}) is blind to "
                  f"{', '.join(manifest['screen_blind_to'])}: it does not represent them; the answer is the truth's"]
    if manifest.get("nothing_to_do"):
        return lines
    computed, rate = manifest.get("vehicles_computed"), manifest.get("vehicles_per_s")
    reused = manifest.get("chunks_reused") or 0
    kernels = f"{manifest['kernels_compiled']} kernels compiled" if manifest.get("kernels_compiled") else "kernels loaded"
    started = f" (+ {startup_s:.1f} s of start-up before it: Python and the imports)" if startup_s is not None else ""
    lines += [
        f"  {t['total_s']:.1f} s{started}: {kernels} {t['compile_s']:.1f} s, sampling+physics {t['chunks_wall_s']:.1f} s"
        f" ({computed:,} vehicles" + (f", {rate:,.0f} vehicles/s" if rate else "")
        + (f"; {reused} chunks of an earlier invocation reused" if reused else "") + ")"
        f", aggregation {t['aggregate_s']:.1f} s" + (f", truth runs {t['truth_s']:.1f} s" if truth is not None else ""),
        f"  peak RSS {manifest['peak_rss_mb']:,.0f} MB; summed over workers: sampling {t['sampling_s']:.1f} s,"
        f" physics {t['physics_s']:.1f} s, writing {t['writing_s']:.1f} s",
    ]
    return lines


def allocation_lines(result) -> list[str]:
    """`allocate`: every figure with its model, the truth's answer first when confirmed at it."""
    from tolerance.confirm import allocation_lines as lines

    return lines(result.as_dict(), result.found.curve[result.found.curve["traced"]], result.found.paths)


def sensitivity_lines(result, payload: dict) -> list[str]:
    found = result.found
    screen = " (the screen)" if result.truth else ""
    lines = [f"{result.campaign}: at {result.model} fidelity{screen}: P(lock-in) = {found.p_lockin:.3g}; Sobol indices"
             f" (first-order / total, +- {100 * found.confidence:g}% interval) and P(lock-in) with one width halved"
             f" ({found.source}):"]  # fmt: skip

    def indices(t: dict, output: str) -> str:
        if not math.isfinite(t["total"][output]):
            return "no lock-in in the Sobol' design: see P if halved"
        return (f"{t['first_order'][output]:6.3f} +- {t['first_order_conf'][output]:.3f} / "
                f"{t['total'][output]:6.3f} +- {t['total_conf'][output]:.3f}")  # fmt: skip

    for path, t in payload["tolerances"].items():
        few = "" if t["p_if_halved_ess"] >= 50 else f"; only {t['p_if_halved_ess']:.0f} effective samples: an order of magnitude at best"
        few += "; direct run" if t["p_if_halved_by"].startswith("direct") else ""
        lines += [f"  {path}", f"    margin    {indices(t, 'lockin_margin')}", f"    lock-in   {indices(t, 'lockin')}",
                  f"    halved:   P = {t['p_if_halved']:.3g} ({t['p_if_halved_bounds'][0]:.3g} .. {t['p_if_halved_bounds'][1]:.3g}{few})"]  # fmt: skip
    if result.truth:
        from tolerance.confirm import halving_line

        lines.append(halving_line(payload, result.model))
    lines.append(f"  {found.runs:,} {result.model} runs" + (f"; figure -> {result.out}" if result.out else ""))
    return lines


def _design_figures(p: Point) -> str:
    return (f"{p.lockin.p:9.4g} [{p.lockin.ci_low:.3g}, {p.lockin.ci_high:.3g}]  {p.bad.p:9.4g} "
            f"[{p.bad.ci_low:.3g}, {p.bad.ci_high:.3g}]")  # fmt: skip


def design_lines(study: Study, moved: list[str], summary: Path) -> list[str]:
    """The study in words: each figure with its model, the moved tolerances, the answer."""
    base, best, confirm = study.base, study.best, study.confirmation
    screen = base.delta_vs_base.model
    names = ", ".join(v.path for v in study.variables)
    out_lines = [f"{study.campaign}: design study of {names}, {len(study.points)} points; every point flies the same "
                 "sampled tolerances (common random numbers)",
                 f"  P(lock-in) and P(any bad outcome = lock-in or a limit) at {base.lockin.model} fidelity, one-sided "
                 f"bounds; the change of P(bad) against the baseline design from paired vehicles, at {screen} fidelity"]  # fmt: skip
    out_lines += [f"  {m}" for m in moved]
    header = "  ".join(f"{v.path:>22}" for v in study.variables)
    out_lines.append(f"  {header}  {'P(lock-in) [low, high]':>30}  {'P(bad) [low, high]':>30}  dP(bad) vs base [low, high]")
    for p in [base, *study.points]:
        values = "  ".join(f"{p.values[v.path]:>22.5g}" for v in study.variables)
        d = p.delta_vs_base
        tag = "  (baseline)" if p is base else ""
        out_lines.append(f"  {values}  {_design_figures(p)}  {d.p:+.4g} [{d.ci_low:+.3g}, {d.ci_high:+.3g}]{tag}")
    where = ", ".join(f"{k} = {v:.5g}" for k, v in best.values.items())
    out_lines.append(f"  chosen design (least {study.objective}): {where}: {study.objective} = "
                     f"{best.objective(study.objective):.4g}")  # fmt: skip
    if confirm is not None:
        out_lines.append(f"  confirmed on fresh vehicles (another seed): P(lock-in) {confirm.lockin.p:.4g} "
                         f"[{confirm.lockin.ci_low:.3g}, {confirm.lockin.ci_high:.3g}], P(bad) {confirm.bad.p:.4g} "
                         f"[{confirm.bad.ci_low:.3g}, {confirm.bad.ci_high:.3g}] at {confirm.lockin.model} fidelity")  # fmt: skip
    out_lines.append(f"  {study.runs:,} model runs; points' runs in {Path(study.base.run_dir).parent}, table and figures in {summary}")
    return out_lines
