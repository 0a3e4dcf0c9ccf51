"""What the input boundary knows of an estimator, a campaign's `method`, before anything runs:
the models it runs, how many runs it holds at once, whether its samples carry weights. The
checks of a campaign (its budget, its memory, the fields its answer's model must represent)
ask these facts, never the method's name. The designs (tolerance.campaign.designs) are these
objects with their runs; `register_design` adds a design's facts here, the defaults of Method
filling in any it leaves out.
"""

from __future__ import annotations

MONTE_CARLO, IMPORTANCE = "monte_carlo", "importance"  # the built-in methods: plain draws, adaptive importance sampling


class Method:
    """The facts of a method, by default those of plain draws of the campaign's `samples` in
    chunks, the screen on every one and the truth model (when it has one) after it.

    description : one line for the campaign's `method` field.
    chunked : it draws the campaign's `samples` in chunks (the same vehicles whatever the
        method's other settings: a design study compares them point by point).
    weighted : its samples carry importance weights (samples.parquet's `weight` and `stage`,
        proposal.json): their report and sensitivity indices are reweighted.
    sampled_model(campaign) : the model whose runs it makes first.
    truth_model(campaign) : the model it runs after it on some of the samples, or None.
    batch_runs(campaign) : the runs one worker holds at once.
    held_runs(campaign) : the runs whose rows the run holds at once at its end.
    """

    description = "`samples` plain draws"
    chunked = True
    weighted = False

    def sampled_model(self, campaign) -> str:
        return campaign.models.screen

    def truth_model(self, campaign) -> str | None:
        return campaign.models.truth_model

    def batch_runs(self, campaign) -> int:
        return min(campaign.chunk_size, campaign.samples)

    def held_runs(self, campaign) -> int:
        return campaign.samples


class ImportanceMethod(Method):
    """Adaptive importance sampling on the screen's or the truth's model (importance.model), in
    one process: a level's runs at once, every level's and the final ones kept."""

    description = "adaptive importance sampling of lock-in"
    chunked = False
    weighted = True

    def sampled_model(self, campaign) -> str:
        return campaign.importance_model

    def truth_model(self, campaign) -> None:
        return None  # importance.model: truth samples the truth itself

    def batch_runs(self, campaign) -> int:
        return campaign.importance.runs_per_level

    def held_runs(self, campaign) -> int:
        spec = campaign.importance
        return spec.runs_per_level * spec.max_levels + spec.final_runs


METHODS: dict[str, Method] = {MONTE_CARLO: Method(), IMPORTANCE: ImportanceMethod()}
FACTS = ("chunked", "weighted", "sampled_model", "truth_model", "batch_runs", "held_runs")


def as_method(design) -> Method:
    """The facts of `design`: its own where it has them, Method's defaults for the others (its
    name for a missing description)."""
    if isinstance(design, Method):
        return design
    facts = Method()
    facts.description = getattr(design, "description", design.name)
    for name in FACTS:
        if hasattr(design, name):
            setattr(facts, name, getattr(design, name))
    return facts


def method_of(campaign) -> Method:
    return METHODS[campaign.method]


def answer_model(campaign) -> str:
    """The model whose probability is the campaign's answer (its gate's): the one the method
    runs last, its truth when it runs one, else the model it samples."""
    method = method_of(campaign)
    return method.truth_model(campaign) or method.sampled_model(campaign)
