"""Tolerance widths: which parameter of a tolerance is its width, a campaign with some widths
scaled, and the likelihood ratio that reweights samples of one campaign to another.

A width path is the campaign's own dotted path, as `--set` takes it: a width field
(`tolerances.asymmetry.cn0.std`, `tolerances.asymmetry.cg_offset.radius.scale`), or a
tolerance or sub-distribution itself (`tolerances.asymmetry.cn0`,
`tolerances.asymmetry.cg_offset.radius`), which scales its width: the std of a normal or
truncnormal (its bounds stay), the sigma of a lognormal, the scale of a Rayleigh, the
half-width of a uniform about its centre, a polar tolerance's radius.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.tolerances import DISTRIBUTIONS
from tolerance.specs.loading import SpecError, build

PREFIX = "tolerances."


def resolve(campaign: CampaignSpec, path: str) -> tuple[str, tuple[str, ...]]:
    """(tolerance key, path within its rule) of a width path; SpecError naming what to write."""
    rest = path.removeprefix(PREFIX)
    keys = [k for k in campaign.tolerances if rest == k or rest.startswith(f"{k}.")]
    if not path.startswith(PREFIX) or not keys:
        raise SpecError(
            f"--scale {path}: not a tolerance of campaign {campaign.name!r}; give a width path such as "
            f"`tolerances.<key>.std` or `tolerances.<key>`, with a key of: {', '.join(campaign.tolerances)}"
        )
    key = max(keys, key=len)
    if campaign.correlation is not None and key in campaign.correlation.paths:
        raise SpecError(f"--scale {path}: `{key}` is correlated; scaling correlated tolerances is not supported")
    sub = tuple(s for s in rest[len(key) + 1 :].split(".") if s)
    _scale_node(campaign.tolerances[key].model_dump(), sub, 2.0, path)  # refuses what is not a width
    return key, sub


def default_paths(campaign: CampaignSpec) -> list[str]:
    """Every tolerance that has a width (all but the fixed ones), as width paths."""
    return [f"{PREFIX}{k}" for k, d in campaign.tolerances.items() if d.varies]


def _scale_dist(rule: dict[str, Any], s: float, path: str) -> dict[str, Any]:
    name = rule["dist"]
    scaled_rule = DISTRIBUTIONS[name].scale_rule(rule, s)
    if scaled_rule is None:
        raise SpecError(f"--scale {path}: a `{name}` tolerance has no width to scale")
    return scaled_rule


def _scale_node(rule: dict[str, Any], sub: tuple[str, ...], s: float, path: str) -> dict[str, Any]:
    if not sub:
        return _scale_dist(rule, s, path)
    head, tail = sub[0], sub[1:]
    if isinstance(rule.get(head), dict):
        return {**rule, head: _scale_node(rule[head], tail, s, path)}
    width = getattr(DISTRIBUTIONS[rule["dist"]], "width_field", None)
    if not tail and head == width:
        return {**rule, head: rule[head] * s}
    widths = f"`{width}`" if width else "none by field (name the tolerance itself)"
    raise SpecError(f"--scale {path}: `{head}` is not the width of a `{rule['dist']}` (its width field: {widths})")


def scaled(campaign: CampaignSpec, paths: list[str], s: float) -> CampaignSpec:
    """The campaign with the widths at `paths` multiplied by s (> 0)."""
    data = campaign.model_dump(mode="json")
    for path in paths:
        key, sub = resolve(campaign, path)
        data["tolerances"][key] = _scale_node(data["tolerances"][key], sub, s, path)
    return build(CampaignSpec, data, f"campaign {campaign.name!r} with widths scaled by {s:g}")


def log_density_ratio(base: CampaignSpec, other: CampaignSpec, samples: pd.DataFrame) -> np.ndarray:
    """log f_other(x) - log f_base(x) of each sample (n,): the factor that turns a weight for
    `base`'s tolerances into one for `other`'s (same keys, independent tolerances that differ)."""
    total = np.zeros(len(samples))
    for key, dist in other.tolerances.items():
        for (column, new), (_, old) in zip(dist.parts(key), base.tolerances[key].parts(key)):
            if new != old:
                x = samples[column].to_numpy(dtype=float)
                total += new.log_density(x) - old.log_density(x)
    return total


def covers(base: CampaignSpec, other: CampaignSpec) -> bool:
    """Whether every value `other` can draw is one `base` can (reweighting needs it)."""
    for key, dist in other.tolerances.items():
        for (_, new), (_, old) in zip(dist.parts(key), base.tolerances[key].parts(key)):
            lo, _, hi, _ = new.support()
            old_lo, _, old_hi, _ = old.support()
            if lo < old_lo or hi > old_hi:
                return False
    return True


def width_values(campaign: CampaignSpec, paths: list[str]) -> dict[str, dict[str, Any]]:
    """The rule of each named tolerance in `campaign` (key -> its fields), to say which set an answer is for."""
    return {key: campaign.tolerances[key].model_dump() for key in dict.fromkeys(resolve(campaign, p)[0] for p in paths)}
