"""`tolerance report` of an importance-sampled run (`method: importance`): the gated probability
with the gate's bounds and trust checks, the proposal (which tolerances it shifted, and how),
the cross-entropy levels, the effective sample sizes and weighted histograms.

Read from the run directory, each file verified against the manifest (tolerance.campaign.
integrity): samples.parquet (every run with its stage, level, component and weight phi/q),
proposal.json (the final proposal, the level table and the trust diagnostics). The headline is
the gate's (tolerance.gate.evaluate recomputes the bounds from lockin.parquet); a run whose
estimate failed a trust check is reported with the checks and the gate's refusal in place of a
verdict. Weighted figures use the final stage only: its samples are the estimate's.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from tolerance import __version__
from tolerance.campaign import integrity, store
from tolerance.campaign.importance import BATCH_RUNS
from tolerance.campaign.integrity import CheckedRun
from tolerance.campaign.rare_event import columns_of
from tolerance.campaign.sampling import normal_dimensions
from tolerance.campaign.trust import MAX_CV, MIN_COVERED, MIN_ESS_EVENTS, PILOT_CV_FACTOR
from tolerance.campaign.weighted import estimate, kish
from tolerance.gate import Verdict, evaluate
from tolerance.models import get_model
from tolerance.report import figures
from tolerance.report import weighted_figures as wf
from tolerance.report.rows import LOAD_FACTOR, amount, limit_name, tolerance_rows
from tolerance.report.page import ENV
from tolerance.report.publish import check_target, png_bytes, publish
from tolerance.report.run_data import sample_columns
from tolerance.report.style import level, pct, pct_range, quantity, significant, smallest_text_pt
from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.loading import SpecError
from tolerance.specs.vehicle import VehicleConfig

HISTOGRAM_BINS = 60
STAGE_COLUMNS = ("stage", "level", "component", "weight", "event")
# The trust checks of tolerance.campaign.trust, by the prefix of their failure sentences.
CHECKS = (("levels", "the cross-entropy levels reached lock-in (γ = 1)"),
          ("effective events", f"Kish's effective lock-ins of the final stage ≥ {MIN_ESS_EVENTS:g}"),
          ("CV", f"CV of the estimate ≤ {MAX_CV:g}"),
          ("pilot coverage", f"the proposal covers ≥ {100 * MIN_COVERED:g}% of the nominal draws' lock-ins"),
          ("pilot CV", f"the CV the nominal draws' lock-ins predict ≤ {PILOT_CV_FACTOR:g}× the reported one (or {MAX_CV:g})"))  # fmt: skip


@dataclass(frozen=True)
class WeightedRun:
    """An importance-sampled run: verdict None (and `refusal`, the gate's reason) when its
    estimate failed a trust check; samples: every run, the report's columns; proposal:
    proposal.json (proposal, levels, diagnostics)."""

    run_dir: Path
    manifest: dict
    campaign: CampaignSpec
    vehicle: VehicleConfig
    verdict: Verdict | None
    refusal: str | None
    samples: pd.DataFrame
    proposal: dict

    @property
    def lock(self) -> dict:
        return self.manifest["lockin"]

    @property
    def model_label(self) -> str:
        return get_model(self.lock["model"], self.campaign.models.external).label

    @property
    def final(self) -> pd.DataFrame:
        return self.samples[self.samples["stage"] == "final"]


def load_weighted_run(run_dir: Path, checked: CheckedRun) -> WeightedRun:
    manifest = checked.manifest
    campaign, vehicle = store.run_inputs(manifest)
    refusal, verdict = None, None
    try:
        verdict = evaluate(run_dir, checked=checked)
    except SpecError as exc:
        if manifest["lockin"].get("converged") is True:
            raise
        refusal = str(exc)
    columns = list(dict.fromkeys([*sample_columns(campaign), *STAGE_COLUMNS]))
    samples = integrity.read_table(run_dir, manifest, store.SAMPLES, columns)
    if len(samples) != manifest["lockin"].get("model_runs") or (samples["stage"] == "final").sum() != manifest["lockin"]["n"]:
        raise SpecError(f"{run_dir / store.SAMPLES} has {len(samples):,} runs where the manifest has {manifest['lockin'].get('model_runs')}"
                        f" ({manifest['lockin']['n']:,} final): it is not this run's")  # fmt: skip
    try:
        proposal = json.loads(integrity.verified_bytes(run_dir, manifest, store.PROPOSAL))
    except ValueError:
        proposal = None
    if not (isinstance(proposal, dict) and {"proposal", "levels", "diagnostics"} <= set(proposal)
            and {"means", "covs", "weights", "defensive"} <= set(proposal["proposal"])):  # fmt: skip
        raise SpecError(f"{run_dir / store.PROPOSAL} is not the proposal file this version of tolerance writes")
    return WeightedRun(Path(run_dir), manifest, campaign, vehicle, verdict, refusal, samples, proposal)


def headline(run: WeightedRun) -> dict:
    """The gated probability at the sampled model's fidelity, with the gate's bounds and the
    effective sample sizes; the run's own figures (not gated) when the gate refused it."""
    lock, model, final = run.lock, run.model_label, run.final
    gated = run.verdict
    p, low, high = (gated.p_lockin, gated.ci_low, gated.ci_high) if gated else (lock["p_lockin"], lock["ci_low"], lock["ci_high"])
    confidence = run.campaign.gate.confidence
    ess = kish(final["weight"].to_numpy())
    basis = [f"{len(final):,} final-stage {model} runs drawn from the proposal, each carrying its weight φ/q "
             f"({lock['model_runs']:,} model runs with the {len(run.proposal['levels'])} cross-entropy levels); "
             f"{lock['n_lockin']:,} of them locked in.",
             f"Effective sample size (Kish) {ess:,.0f} of the final stage's weights, {lock['ess_events']:,.1f} of its lock-ins; "
             f"CV {significant(lock['cv']) if lock['cv'] is not None else 'infinite'}.",
             "Method importance: adaptive cross-entropy proposal, weighted Clopper–Pearson bounds on an effective count."]  # fmt: skip
    if gated is not None and np.isfinite(gated.effective_sample_size):
        basis.append(f"The bound is worth {gated.effective_sample_size:,.0f} plain {model} runs.")
    return {"what": f"P(persistent lock-in) at {model} fidelity, importance-sampled", "value": pct(p),
            "bounds": f"{pct_range(low, high)} (each one-sided at {level(confidence)})", "basis": basis,
            "gated": gated is not None}  # fmt: skip


def check_rows(run: WeightedRun) -> list[dict]:
    """Each trust check, its value in this run and whether it passed (from the recorded failures)."""
    d, failed = run.lock["diagnostics"], run.lock["diagnostics"]["failed"]
    values = {"levels": f"last γ {significant(run.proposal['levels'][-1]['gamma'])}", "effective events": f"{d['ess_events']:,.1f}",
              "CV": "infinite" if d["cv"] is None else significant(d["cv"]),
              "pilot coverage": "no lock-in among the nominal draws" if d["pilot_covered"] is None else pct(d["pilot_covered"]),
              "pilot CV": "no lock-in among the nominal draws" if d["pilot_cv"] is None else significant(d["pilot_cv"])}  # fmt: skip
    applies = {"pilot coverage": d["pilot_covered"] is not None, "pilot CV": d["pilot_cv"] is not None}
    rows = []
    for name, rule in CHECKS:
        fails = [f for f in failed if f.startswith(f"{name}:")]
        state = "failed" if fails else ("passed" if applies.get(name, True) else "not applicable")
        rows.append({"name": name, "rule": rule, "value": values[name], "state": state})
    return rows


def proposal_rows(run: WeightedRun) -> tuple[list[str], list[dict]]:
    """(fields, rows): per component of the proposal (and the nominal share), its weight, its
    mean and spread in the sampler's standard-normal coordinates, and its centre in each
    perturbed field's units beside the nominal (z = 0)."""
    p = run.proposal["proposal"]
    means, covs, weights, defensive = np.array(p["means"]), np.array(p["covs"]), np.array(p["weights"]), float(p["defensive"])
    dims = normal_dimensions(run.campaign)
    fields = list(run.campaign.perturbed_fields)
    centres = columns_of(run.campaign, np.vstack([np.zeros((1, means.shape[1])), means]), np.arange(means.shape[0] + 1))
    # the sampler's clipped uniforms leave a median of 0 as ~1e-11: shown as 0 below a millionth of the field's spread
    spread = {f: float(np.nanstd(run.final[f].to_numpy(dtype=float))) for f in fields}
    centres = {f: np.where(np.abs(centres[f]) < 1e-6 * spread[f], 0.0, centres[f]) for f in fields}
    rows = [{"name": "nominal density (defensive share)", "weight": pct(defensive), "shift": "none (z = 0, σ = 1)",
             "centre": [significant(float(centres[f][0])) for f in fields]}]  # fmt: skip
    for k in range(means.shape[0]):
        std = np.sqrt(np.diagonal(covs[k]))
        shift = ", ".join(f"{d} {means[k, i]:+.2f} (σ {std[i]:.2f})" for i, d in enumerate(dims))
        rows.append({"name": f"component {k + 1}", "weight": pct((1 - defensive) * weights[k] / weights.sum()), "shift": shift,
                     "centre": [significant(float(centres[f][k + 1])) for f in fields]})  # fmt: skip
    return [quantity(f, run.vehicle).html for f in fields], rows


def level_rows(run: WeightedRun) -> list[dict]:
    return [{"level": int(r["level"]), "gamma": significant(r["gamma"]), "runs": int(r["runs"]), "events": int(r["events"]),
             "elite": int(r["elite"]), "components": int(r["components"]), "mean_norm": f"{r['mean_norm']:.2f}",
             "max_std": f"{r['max_std']:.2f}"} for r in run.proposal["levels"]]  # fmt: skip


def _limit_estimates(run: WeightedRun) -> list[tuple[str, str, float, dict]]:
    """(column, name, threshold, weighted estimate of P(column > threshold)) per limit, final stage."""
    final, confidence = run.final, run.campaign.gate.confidence
    w, batches = final["weight"].to_numpy(), max(len(final) // BATCH_RUNS, 1)
    out = []
    for column, threshold in run.campaign.limits.items():
        e = estimate(w, final[column].to_numpy(dtype=float) > threshold, confidence, run.lock["defensive"], batches)
        out.append((column, limit_name(column, threshold), threshold, e.as_dict()))
    return out


def _weighted_histogram(values: np.ndarray, weights: np.ndarray, edges: np.ndarray, density: bool) -> np.ndarray:
    finite = np.isfinite(values)
    counts, _ = np.histogram(values[finite], bins=edges, weights=weights[finite])
    if density:
        total = counts.sum() * np.diff(edges)
        return counts / total if counts.sum() > 0 else counts
    return counts / max(len(values), 1)  # the mean of w 1[bin]: the estimated share of the vehicles in the bin


def outcome_figure(run: WeightedRun, limits: list):
    final, w = run.final, run.final["weight"].to_numpy()
    panels = []
    for column in dict.fromkeys([LOAD_FACTOR, *run.campaign.limits]):
        values = final[column].to_numpy(dtype=float)
        marks = [(t, f"limit {amount(c, t)}: P(exceed) = {pct(e['p'])} ({pct_range(e['ci_low'], e['ci_high'])})")
                 for c, _, t, e in limits if c == column]  # fmt: skip
        top = max([np.nanmax(values, initial=0.0)] + [1.05 * t for t, _ in marks])
        edges = np.linspace(min(np.nanmin(values, initial=0.0), 0.0), top, HISTOGRAM_BINS + 1)
        panels.append((quantity(column), _weighted_histogram(values, w, edges, False), edges, marks))
    return figures.outcome_distributions(panels, run.model_label, per_bin="share of vehicles per bin (weighted)",
                                         samples="final-stage samples weighted by φ/q: the campaign's tolerances")


def field_figure(run: WeightedRun):
    final = run.final
    w, event = final["weight"].to_numpy(), final["event"].to_numpy(dtype=bool)
    panels = []
    for field in run.campaign.perturbed_fields:
        values = final[field].to_numpy(dtype=float)
        edges = np.linspace(np.nanmin(values), np.nanmax(values) + (np.nanmax(values) == np.nanmin(values)), HISTOGRAM_BINS + 1)
        panels.append((quantity(field, run.vehicle), edges, _weighted_histogram(values, np.ones_like(w), edges, True),
                       _weighted_histogram(values, w, edges, True), _weighted_histogram(values[event], w[event], edges, True)))
    return wf.weighted_fields(panels, run.model_label)


def levels_figure(run: WeightedRun):
    t = pd.DataFrame(run.proposal["levels"])
    return wf.levels(*(t[c].to_numpy() for c in ("level", "gamma", "runs", "events", "elite")), run.model_label)


PAGE = """{% extends "base.html" %}
{% block body %}
<h1>{{ title }}</h1>
<p class="muted">Persistent roll resonance under manufacturing tolerances, by importance sampling: the {{ model }}
(<code>{{ run.lock.model }}</code>) flown on samples drawn from a proposal fitted to lock-in, each weighted back to the
campaign's own tolerances by its likelihood ratio φ/q.</p>
<section id="headline" class="headline alone"><div class="card answer"><div class="what">{{ headline.what }}</div>
<div class="value">{{ headline.value }}</div><div class="bounds">bounds {{ headline.bounds }}</div>
{% for line in headline.basis %}<p>{{ line }}</p>{% endfor %}</div></section>
{% if run.verdict %}<div class="verdict {{ 'pass' if run.verdict.passed else 'fail' }}">{{ run.verdict.line }}</div>
{% else %}<div class="verdict fail">Not gated: {{ run.refusal }}</div>{% endif %}
<nav>{% for s in sections %}<a href="#{{ s.id }}">{{ s.title }}</a>{% endfor %}</nav>
{% for s in sections %}
<h2 id="{{ s.id }}">{{ s.title }}</h2>
<p>{{ s.text }}</p>
{% if s.id == "summary" %}
<table><tr><th>campaign</th><td>{{ run.campaign.name }}</td></tr>
<tr><th>config hash</th><td class="mono">{{ run.manifest.config_hash }}</td></tr>
<tr><th>vehicle</th><td>{{ run.vehicle.name }}</td></tr>
<tr><th>model</th><td><code>{{ run.lock.model }}</code> ({{ model }}, the campaign's {{ run.lock.fidelity }})</td></tr>
<tr><th>sampling</th><td>{{ settings }}</td></tr>
<tr><th>made by</th><td>tolerance {{ run.manifest.versions.tolerance }} (run), {{ version }} (report)</td></tr></table>
<table id="tolerances"><tr><th>field</th><th>quantity</th><th>unit</th><th>distribution (in the field's unit)</th></tr>
{% for t in tolerances %}<tr><td><code>{{ t.key }}</code></td><td>{{ t.name }}</td><td>{{ t.unit }}</td><td>{{ t.dist }}</td></tr>
{% endfor %}</table>
<table id="limits"><tr><th>outcome (weighted, final stage)</th><th>probability</th><th>bounds</th></tr>
{% for _, name, _, e in limits %}<tr><td>{{ name }}</td><td class="num">{{ pct(e.p) }}</td><td class="num">{{ pct_range(e.ci_low, e.ci_high) }}</td></tr>
{% endfor %}</table>
{% elif s.id == "trust" %}
<table id="trust-checks"><tr><th>check</th><th>required</th><th>this run</th><th>result</th></tr>
{% for c in checks %}<tr><td>{{ c.name }}</td><td>{{ c.rule }}</td><td class="num">{{ c.value }}</td><td class="{{ 'warning' if c.state == 'failed' }}">{{ c.state }}</td></tr>
{% endfor %}</table>
{% for f in run.lock.diagnostics.failed %}<p class="warning">{{ f }}</p>{% endfor %}
{% elif s.id == "proposal" %}
<table id="proposal-table"><tr><th>part</th><th>share of draws</th><th>shift in the sampler's coordinates (mean, σ)</th>{% for f in fields %}<th>{{ f }}</th>{% endfor %}</tr>
{% for r in proposal %}<tr><td>{{ r.name }}</td><td class="num">{{ r.weight }}</td><td>{{ r.shift }}</td>{% for c in r.centre %}<td class="num">{{ c }}</td>{% endfor %}</tr>
{% endfor %}</table>
{% elif s.id == "levels" %}
<table id="levels-table"><tr><th>level</th><th>γ reached</th><th>runs</th><th>lock-ins</th><th>elite</th><th>components fitted</th><th>largest |mean|</th><th>largest σ</th></tr>
{% for r in levels %}<tr><td class="num">{{ r.level }}</td><td class="num">{{ r.gamma }}</td><td class="num">{{ "{:,}".format(r.runs) }}</td><td class="num">{{ "{:,}".format(r.events) }}</td><td class="num">{{ "{:,}".format(r.elite) }}</td><td class="num">{{ r.components }}</td><td class="num">{{ r.mean_norm }}</td><td class="num">{{ r.max_std }}</td></tr>
{% endfor %}</table>
{% endif %}
{% for src, caption in s.images %}<figure><img src="{{ src }}" alt="{{ caption }}" width="1000"><figcaption>{{ caption }}</figcaption></figure>
{% endfor %}
{% endfor %}
{% endblock %}
"""


def build_weighted_report(run_dir: Path, checked: CheckedRun, out: Path | None = None) -> dict:
    """Write the report of an importance-sampled run into `out` (default RUN_DIR/report)."""
    started = time.perf_counter()
    run = load_weighted_run(Path(run_dir), checked)
    out = check_target(Path(run_dir) / "report" if out is None else out)
    model, s = run.model_label, run.campaign.importance
    limits = _limit_estimates(run)
    fields, proposal = proposal_rows(run)
    sections = [
        ("summary", "Summary", f"The campaign, its tolerances and its limits, each limit's probability estimated from the same "
         f"weighted final-stage {model} runs (unbiased, but the proposal was fitted to lock-in, not to them).", []),
        ("trust", "Trust checks", "The checks the gate enforces before it reads the bound (docs/decisions.md, 'Rare events'): "
         "an estimate that fails one is unbiased but its bound may cover far less often than it says.", []),
        ("proposal", "The proposal", f"A mixture of Student-t components ({s.dof:g} degrees of freedom) in the sampler's "
         "standard-normal coordinates of the tolerances (z = 0 is each tolerance's median, a polar tolerance's offset two "
         "coordinates), with a defensive share of the nominal density; each part's centre in the fields' units.", []),
        ("levels", "Cross-entropy levels", f"Each level's {model} runs, the score level γ it reached and the elite the next "
         "proposal was fitted to; the final stage draws fresh samples from the last proposal.",
         [("levels.png", f"The levels of the proposal, {model} runs (unweighted counts).", levels_figure(run))]),
        ("weighted", "Weighted distributions", f"Histograms of the final stage's {model} runs, each sample carrying its "
         "weight φ/q, so that they stand for the campaign's own tolerances.",
         [("weighted-outcomes.png", f"Weighted histograms of the maximum load factor and every limited column ({model}).",
           outcome_figure(run, limits)),
          ("weighted-fields.png", f"Weighted histograms of every perturbed field: the tolerances, the proposal's draws and "
           f"where the {model}'s lock-ins come from.", field_figure(run))]),
    ]  # fmt: skip
    files, text_pt = {}, {}
    for *_, items in sections:
        for name, _, fig in items:
            files[name], text_pt[name] = png_bytes(fig), smallest_text_pt(fig)
    settings = (f"{s.runs_per_level:,} runs per level, at most {s.max_levels} levels, {s.final_runs:,} final runs"
                f"{'' if s.target_cv is None else f' (stopping at CV {s.target_cv:g})'}, {s.components} components, "
                f"defensive share {level(s.defensive)}, elite {level(s.elite_fraction)}, seed {run.campaign.seed}")  # fmt: skip
    page = ENV.from_string(PAGE).render(
        title=f"{run.campaign.name}: roll-resonance tolerance report (importance sampling)", run=run, model=model,
        headline=headline(run), sections=[{"id": k, "title": t, "text": x, "images": [(f, c) for f, c, _ in i]} for k, t, x, i in sections],
        settings=settings, tolerances=tolerance_rows(run), limits=limits, checks=check_rows(run), fields=fields, proposal=proposal,
        levels=level_rows(run), version=__version__)  # fmt: skip
    files["index.html"] = page.encode()
    record = {"tool": "tolerance", "kind": "campaign report", "method": run.lock["method"], "version": __version__,
              "run_dir": str(run.run_dir), "campaign": run.campaign.name, "config_hash": run.manifest["config_hash"],
              "model": run.lock["model"], "runs": int(run.lock["model_runs"]), "final_runs": int(run.lock["n"]),
              "files": sorted(files), "smallest_text_pt": text_pt,
              "verdict": run.verdict.line if run.verdict else None, "refusal": run.refusal}  # fmt: skip
    publish(out, files, record)
    return {"out": str(out), **record, "timings_s": {"total_s": time.perf_counter() - started}}
