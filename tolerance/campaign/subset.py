"""The 6-DOF check of a campaign: which samples, and the side-by-side comparison."""

from __future__ import annotations

import numpy as np
import pandas as pd

from tolerance.physics.classify import CLASSES, PERSISTENT_LOCKIN, SUPERCRITICAL
from tolerance.specs.campaign import SixDof

COMPARED = ("roll_class", "delta_p_max_q_rad_s", "max_load_factor_g", "lockin_margin")
# Spawn key of the subset's generator, apart from every sampling block's (block indices >= 0).
SUBSET_KEY = (2**32 - 1,)


def select_subset(margin: np.ndarray, spec: SixDof, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Sorted row indices of the 6-DOF subset, and which of them were drawn at random (the
    rest were chosen for being near the boundary).

    random: `spec.samples` rows uniformly without replacement. stratified: a `random_fraction`
    share at random, the rest the rows whose lock-in margin is nearest 1 (the held / not-held
    boundary, where the two models are most likely to differ), ties by row order."""
    n = margin.size
    size = min(spec.samples, n)
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=SUBSET_KEY)))
    n_random = size if spec.select == "random" else int(round(size * spec.random_fraction))
    chosen = rng.choice(n, size=n_random, replace=False) if n_random else np.array([], dtype=np.int64)
    if size > n_random:
        distance = np.abs(np.asarray(margin, dtype=float) - 1.0)
        distance[chosen] = np.inf
        nearest = np.argsort(distance, kind="stable")[: size - n_random]
        chosen = np.concatenate([chosen, nearest])
    order = np.argsort(chosen, kind="stable")
    return chosen[order], (np.arange(chosen.size) < n_random)[order]


def compare(sample_id: np.ndarray, at_random: np.ndarray, analytical: pd.DataFrame, sixdof: pd.DataFrame) -> pd.DataFrame:
    """One row per checked sample: how it was chosen (`selection`: random or boundary), the
    analytical and 6-DOF figures side by side, `agree` when both put it in the same class."""
    table = {"sample_id": sample_id, "selection": np.where(at_random, "random", "boundary")}
    for column in COMPARED:
        table[f"analytical_{column}"] = analytical[column].to_numpy()
        table[f"sixdof_{column}"] = sixdof[column].to_numpy()
    out = pd.DataFrame(table)
    out["agree"] = out["analytical_roll_class"].astype(str).to_numpy() == out["sixdof_roll_class"].astype(str).to_numpy()
    return out


def agreement(table: pd.DataFrame) -> dict[str, float | None]:
    """Share of agreeing classes: overall, in the random share (an estimate for the whole
    campaign) and in the boundary share (where the models are most likely to differ); and
    `lockin_confirmed`, the share of the analytical lock-ins that the 6-DOF also holds at or
    ahead of resonance (None when the subset has none)."""

    def share(flags: pd.Series) -> float | None:
        return float(flags.mean()) if len(flags) else None

    locked = table["analytical_roll_class"].astype(str) == CLASSES[PERSISTENT_LOCKIN]
    held = table["sixdof_roll_class"].astype(str).isin([CLASSES[PERSISTENT_LOCKIN], CLASSES[SUPERCRITICAL]])
    return {
        "all": share(table["agree"]),
        **{s: share(table.loc[table["selection"] == s, "agree"]) for s in ("random", "boundary")},
        "lockin_confirmed": share(held[locked]),
    }
