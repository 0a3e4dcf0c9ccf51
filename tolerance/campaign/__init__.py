"""Monte Carlo campaigns: sampling designs and probability tables (pure functions; the runner
orchestrates chunks, storage and the gate on top of them)."""

from tolerance.campaign.sampling import SEED_BLOCK, chunk_ranges, sample_columns
from tolerance.campaign.tables import (
    clopper_pearson,
    probability_tables,
    required_samples,
)

__all__ = ["SEED_BLOCK", "chunk_ranges", "clopper_pearson", "probability_tables", "required_samples", "sample_columns"]
