"""One roll-behaviour class per history, by a stated rule on p(t) and p_cr(t).

With ratio = |p| / p_cr (either sign of p; resonance is at ratio 1), through max q:
- *held* (locked or ahead): the ratio never fell below `lock_floor`. Early in the entry
  p_cr ~ 0, so this tests the span from first resonance on.
  - neither rolled up by `rollup_min_rad_s` nor ever down to ratio 1: NO_RESONANCE (the roll
    rate simply stayed above p_cr);
  - ratio at max q above `supercritical_ratio`: SUPERCRITICAL (roll-up ahead of p_cr);
  - otherwise PERSISTENT_LOCKIN (riding the resonance at max q).
- not held, and p changed sign by max q: ROLL_THROUGH_ZERO (rapid roll-down);
- not held, near resonance (lock_floor <= ratio <= 1/lock_floor) for `breakout_dwell_s` or
  more in all by max q: BREAKOUT (transient lock-in, then lost before max q);
- not held, but reached resonance: TRANSIENT (passed through and moved on);
- otherwise NO_RESONANCE.
"""

from __future__ import annotations

import numpy as np

CLASSES = ("persistent_lockin", "supercritical", "breakout", "roll_through_zero", "transient", "no_resonance")
PERSISTENT_LOCKIN, SUPERCRITICAL, BREAKOUT, ROLL_THROUGH_ZERO, TRANSIENT, NO_RESONANCE = range(len(CLASSES))


def classify(
    min_ratio: np.ndarray,
    ratio_max_q: np.ndarray,
    rollup_rad_s: np.ndarray,
    reached: np.ndarray,
    sign_change: np.ndarray,
    dwell_s: np.ndarray,
    *,
    lock_floor: float,
    supercritical_ratio: float,
    breakout_dwell_s: float,
    rollup_min_rad_s: float,
) -> np.ndarray:
    """Class codes (index into CLASSES), shape (n,), from per-vehicle figures of shape (n,).

    rollup_rad_s : |p| at max q minus |p_i|; reached : ratio fell from above 1 to <= 1 by max q."""
    held = min_ratio >= lock_floor
    rolled = (rollup_rad_s >= rollup_min_rad_s) | reached
    return np.select(
        [
            held & ~rolled,
            held & (ratio_max_q > supercritical_ratio),
            held,
            sign_change,
            dwell_s >= breakout_dwell_s,
            reached | (dwell_s > 0),
        ],
        [NO_RESONANCE, SUPERCRITICAL, PERSISTENT_LOCKIN, ROLL_THROUGH_ZERO, BREAKOUT, TRANSIENT],
        default=NO_RESONANCE,
    ).astype(np.int8)


def is_held(codes: np.ndarray) -> np.ndarray:
    """Locked or ahead through max q: persistent lock-in or supercritical roll-up."""
    return (codes == PERSISTENT_LOCKIN) | (codes == SUPERCRITICAL)
