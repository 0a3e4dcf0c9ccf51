"""The truth budget a gate needs, without running anything (light: `validate` imports it): the
fewest truth runs that could show P below the gate's threshold, and what a campaign's budget
can and cannot decide (tolerance.campaign.sequential runs the looks of `truth_samples: auto`)."""

from __future__ import annotations

import math

from tolerance.specs.methods import method_of

AUTO = "auto"
PASS_SHARE = 0.5  # of the upper error, spent at the first look that could pass (chosen by measurement: docs)


def fewest_runs(threshold: float, confidence: float, share: float = 1.0) -> int:
    """The fewest plain truth runs, none locked in, whose exact upper bound at tail
    (1 - confidence) share is below `threshold`: ln(tail) / ln(1 - P), rounded up."""
    return math.floor(math.log((1.0 - confidence) * share) / math.log1p(-threshold)) + 1


def fewest_auto_runs(threshold: float, confidence: float) -> int:
    """The fewest truth runs at which `truth_samples: auto` could pass: the first passing look
    of a design whose every run weighs the same (stratified designs need a few more)."""
    return fewest_runs(threshold, confidence, PASS_SHARE)


def budget_note(campaign) -> tuple[int, str | None]:
    """(the fewest truth runs that could show P < threshold at the gate's confidence, a sentence
    when the campaign's truth budget cannot, else None) for validate, --dry-run and run; with
    truth_samples: auto the fewest runs of its first passing look; (0, None) without truth runs
    (no truth model, or a method that runs none: importance sampling)."""
    models, gate = campaign.models, campaign.gate
    truth, threshold, confidence = method_of(campaign).truth_model(campaign), gate.max_lockin_probability, gate.confidence
    if truth is None:
        return 0, None
    if models.auto:
        return fewest_auto_runs(threshold, confidence), None
    need = fewest_runs(threshold, confidence)
    if models.truth_samples >= need:
        return need, None
    return need, (f"{models.truth_samples:,} {truth} runs cannot show P < {threshold:g} at {100 * confidence:g}%: that takes at "
                  f"least {need:,} runs with none locked in, ln(1 - C) / ln(1 - P) (more when the budget is split across strata); "
                  f"set models.truth_samples: auto (at most max_truth_samples, now {models.max_truth_samples:,}) or at least {need:,}")


def describe_budget(models) -> str:
    """'truth sixdof on 1,000', or with truth_samples: auto how its runs are sized, or 'no truth model'."""
    if models.truth_model is None:
        return "no truth model"
    if models.auto:
        return f"truth {models.truth_model} in looks until the gate's question is decided (at most {models.max_truth_samples:,} runs)"
    return f"truth {models.truth_model} on {models.truth_samples:,}"
