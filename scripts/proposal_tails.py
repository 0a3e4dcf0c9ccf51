"""Which proposal covers the lock-in set: fitted proposals judged by plain Monte Carlo's lock-ins.

Plain Monte Carlo draws of the nominal density in the importance sampler's space (every
vehicle's point z kept with its lock-in) give lock-ins that are draws of the nominal density
restricted to lock-in. Under a proposal q their weights w = phi/q have mean E[w | lock-in], and
E[w | lock-in]/P - 1 is the relative variance of one final-stage sample: the CV the proposal
truly gives, whatever the run reports. For each form (--forms dof:components, dof 'inf' for a
Gaussian) and seed, the proposal the levels fit, the run's P and reported CV, and that true one.

    python scripts/proposal_tails.py configs/tight-tolerances.yaml --vehicles 4194304 \
        --forms inf:1 5:1 3:1 3:4 --seeds 2001-2006 \
        --set models.screen=analytical --set models.truth=null --set method=importance
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from tolerance.campaign.rare_event import campaign_evaluator, importance_lockin
from tolerance.campaign.sampling import normal_dimensions
from tolerance.models.campaigns import load_campaign

BATCH = 65536
PILOT_SEED = 777


def lockins(config: Path, overrides: list[str], vehicles: int) -> np.ndarray:
    """The points z (k, d) of the lock-ins among `vehicles` plain draws of the nominal density."""
    campaign, vehicle = load_campaign(config, overrides)
    evaluate = campaign_evaluator(campaign, vehicle, campaign.importance_model)
    rng, d, found = np.random.default_rng(PILOT_SEED), len(normal_dimensions(campaign)), []
    for start in range(0, vehicles, BATCH):
        z = rng.standard_normal((min(BATCH, vehicles - start), d))
        found.append(z[evaluate(z)["event"].to_numpy(dtype=bool)])
    return np.concatenate(found)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", type=Path)
    parser.add_argument("--vehicles", type=int, default=4194304)
    parser.add_argument("--forms", nargs="+", default=["inf:1", "3:1"])
    parser.add_argument("--seeds", default="2001-2006")
    parser.add_argument("--set", action="append", default=[], dest="overrides")
    args = parser.parse_args()
    first, last = (int(x) for x in args.seeds.split("-"))
    z = lockins(args.config, args.overrides, args.vehicles)
    p_plain = len(z) / args.vehicles
    print(f"plain Monte Carlo: {len(z)} lock-ins in {args.vehicles:,} vehicles, P = {p_plain:.3g}")
    for form in args.forms:
        dof, components = form.split(":")
        dof_set = "null" if dof == "inf" else dof
        for seed in range(first, last + 1):
            overrides = [*args.overrides, f"seed={seed}", f"importance.dof={dof_set}", f"importance.components={components}"]
            campaign, vehicle = load_campaign(args.config, overrides)
            result = importance_lockin(campaign, vehicle)
            e = result.estimate
            relative_variance = np.exp(result.proposal.log_ratio(z)).mean() / p_plain - 1
            print(f"dof {dof} components {components} seed {seed}: P {e.p:.3g}, CV reported {e.cv:.3f}, relative variance "
                  f"{relative_variance:,.0f}, true CV {np.sqrt(max(relative_variance, 0) / e.n):.3f}, {result.runs:,} runs, "
                  f"{result.proposal.components} component(s)", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
