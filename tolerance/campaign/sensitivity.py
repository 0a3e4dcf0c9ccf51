"""Which tolerance drives lock-in: Sobol indices (SALib) of the lock-in margin and of the lock-in
indicator per tolerance, and P(lock-in) if one tolerance alone were halved.

Sobol indices are computed on the uniforms of the campaign's tolerances, one group per
tolerance (a polar tolerance's radius and angle together): SALib's Saltelli design of
N (G + 2) points for G tolerances, each point through the copula and the inverse CDFs
(tolerance.campaign.sampling) and the model. With correlated tolerances the indices are those
of the copula's independent factors. The indicator's indices need lock-in to be common enough
to be seen in the design (a few hundred lock-ins); the margin's do not.

P(lock-in) with one width halved (tolerance.campaign.widths) is the nominal estimate reweighted
by that tolerance's likelihood ratio f_half(x)/f(x) (at most 2, 4 for a Rayleigh radius; a
halved width draws nothing the full one could not): bounded weights, so always well-behaved. The nominal samples are the design's A and B points (2N scrambled Sobol' points,
each from the nominal distribution) for `method: monte_carlo`, or the final stage of an
importance-sampling run for `method: importance` (rare lock-in). Bounded weights can still be
few: a proposal fitted to the nominal lock-in set holds few samples of the halved one when the
halving moves it, and the few it holds give an estimate far too low with a CV that looks fine
(halving the tight campaign's offset: 1.8e-7 reweighted, 64 effective events, against 2.6e-7
by a direct run, bounds apart). Where the campaign uses importance sampling and the reweighted
estimate has fewer than HALVED_MIN_ESS effective event samples, a direct importance-sampling
run of the halved campaign replaces it; `how` says which each row is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from SALib.analyze import sobol as sobol_analyze
from SALib.sample import sobol as sobol_sample

from tolerance.campaign.allocation import MIN_ESS
from tolerance.campaign.rare_event import importance_lockin, lockin_score
from tolerance.campaign.sampling import U_MAX, U_MIN, columns_from_uniforms, correlate
from tolerance.campaign.weighted import estimate
from tolerance.campaign.widths import PREFIX, log_density_ratio, scaled
from tolerance.models import evaluator
from tolerance.models.batch import make_batch
from tolerance.models.represented import check_flies
from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.limits import check_runs_memory
from tolerance.specs.loading import SpecError
from tolerance.specs.methods import method_of
from tolerance.specs.vehicle import VehicleConfig

DEFAULT_BASE_SAMPLES = 32768  # N: N (G + 2) model runs
OUTPUTS = {"lockin_margin": "lockin_margin", "lockin": "event"}
SENSITIVITY_KEY = 2**32 - 4
HALF = 0.5
HALVED_MIN_ESS = 2 * MIN_ESS  # effective event samples a reweighted importance-sampled row needs


@dataclass(frozen=True)
class Sensitivity:
    """indices : one row per (output, tolerance): first_order, first_order_conf, total,
    total_conf (conf: half-width of SALib's bootstrap interval at `confidence`);
    halved : one row per tolerance: p_if_halved and its bounds, ess_events, how (reweighted or
    a direct run) and runs (of a direct run); p_lockin : the
    nominal estimate the halved ones are reweighted from; source : which samples they are;
    runs : model runs in all."""

    indices: pd.DataFrame
    halved: pd.DataFrame
    p_lockin: float
    source: str
    runs: int
    confidence: float


def _groups(campaign: CampaignSpec) -> list[str]:
    """The tolerance of each uniform dimension (tolerance.campaign.sampling.uniform_dimensions order)."""
    return [key for key, dist in campaign.tolerances.items() for _ in dist.uniform_labels(key)]


def _outcomes(campaign: CampaignSpec, vehicle: VehicleConfig, model: str, u: np.ndarray) -> pd.DataFrame:
    columns = columns_from_uniforms(campaign, np.clip(correlate(campaign, u), U_MIN, U_MAX), np.arange(len(u)))
    outcomes = evaluator(model, vehicle)(make_batch(vehicle, {f: columns[f] for f in campaign.perturbed_fields}))
    score, event = lockin_score(outcomes, vehicle.classifier.supercritical_ratio)
    return pd.concat([pd.DataFrame(columns), outcomes[["lockin_margin"]], pd.DataFrame({"event": event})], axis=1)


def sensitivity(campaign: CampaignSpec, vehicle: VehicleConfig, base_samples: int = DEFAULT_BASE_SAMPLES,
                model: str | None = None) -> Sensitivity:  # fmt: skip
    """Sobol indices and P(lock-in) with each width halved (see the module note); the bounds at
    the campaign's gate confidence; `model` by default CampaignSpec.importance_model."""
    model = model or campaign.importance_model
    check_flies(campaign, vehicle, model, "the sensitivity")
    groups = _groups(campaign)
    keys = [k for k in campaign.tolerances]
    if len(keys) < 2:
        raise SpecError("sensitivity needs at least two tolerances to compare")
    if base_samples < 2 or base_samples & (base_samples - 1):
        raise SpecError(f"--base-samples must be a power of two (Sobol' balance), got {base_samples}")
    check_runs_memory("the sensitivity study", base_samples * (len(groups) + 2), len(campaign.sampled_columns),
                      "use a smaller --base-samples")  # fmt: skip
    problem = {"num_vars": len(groups), "names": [f"u{i}" for i in range(len(groups))],
               "bounds": [[0.0, 1.0]] * len(groups), "groups": groups}  # fmt: skip
    seed = int(np.random.SeedSequence([campaign.seed, SENSITIVITY_KEY]).generate_state(1)[0])
    u = sobol_sample.sample(problem, base_samples, calc_second_order=False, seed=seed)
    frame = _outcomes(campaign, vehicle, model, u)
    confidence = campaign.gate.confidence
    rows = []
    for output, column in OUTPUTS.items():
        y = frame[column].to_numpy(dtype=float)
        if np.ptp(y) == 0:  # no lock-in at all in the design: nothing to apportion
            found = {"S1": np.full(len(keys), np.nan), "S1_conf": np.full(len(keys), np.nan),
                     "ST": np.full(len(keys), np.nan), "ST_conf": np.full(len(keys), np.nan)}  # fmt: skip
        else:
            found = sobol_analyze.analyze(problem, y, calc_second_order=False, conf_level=confidence, seed=seed)
        for i, key in enumerate(keys):
            rows.append({"output": output, "tolerance": f"{PREFIX}{key}", "first_order": float(found["S1"][i]),
                         "first_order_conf": float(found["S1_conf"][i]), "total": float(found["ST"][i]),
                         "total_conf": float(found["ST_conf"][i])})  # fmt: skip
    runs = len(frame)
    if method_of(campaign).weighted:
        result = importance_lockin(campaign, vehicle, model)
        nominal = result.samples[result.samples["stage"] == "final"].reset_index(drop=True)
        weights, source, runs = nominal["weight"].to_numpy(), "reweighted importance-sampling run", runs + result.runs
    else:
        step = len(keys) + 2  # SALib's rows per base point: A, one per group, B
        nominal = pd.concat([frame.iloc[0::step], frame.iloc[step - 1 :: step]], ignore_index=True)
        weights, source = np.ones(len(nominal)), "reweighted A and B points of the Sobol' design"
    halved = _halved(campaign, vehicle, model, nominal, weights, confidence)
    p_lockin = estimate(weights, nominal["event"], confidence, campaign.importance.defensive).p
    return Sensitivity(pd.DataFrame(rows), halved, p_lockin, source, runs + int(halved["runs"].sum()), confidence)


def _halved(campaign: CampaignSpec, vehicle: VehicleConfig, model: str, nominal: pd.DataFrame, weights: np.ndarray,
            confidence: float) -> pd.DataFrame:  # fmt: skip
    weighted = method_of(campaign).weighted
    defensive = campaign.importance.defensive if weighted else 1.0
    rows = []
    for key, dist in campaign.tolerances.items():
        row = {"tolerance": f"{PREFIX}{key}", "runs": 0}
        if not dist.varies:
            rows.append(row | {"p_if_halved": np.nan, "ci_low": np.nan, "ci_high": np.nan, "ess_events": np.nan, "how": "fixed"})
            continue
        half = scaled(campaign, [f"{PREFIX}{key}"], HALF)
        e = estimate(weights * np.exp(log_density_ratio(campaign, half, nominal)), nominal["event"], confidence, defensive)
        how = "reweighted"
        if weighted and e.ess_events < HALVED_MIN_ESS:
            direct = importance_lockin(half, vehicle, model)
            e, how, row["runs"] = direct.estimate, "direct importance-sampling run", direct.runs
        rows.append(row | {"p_if_halved": e.p, "ci_low": e.ci_low, "ci_high": e.ci_high, "ess_events": e.ess_events, "how": how})
    return pd.DataFrame(rows)
