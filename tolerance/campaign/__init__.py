"""Monte Carlo campaigns: sampling designs and probability tables (pure functions; the runner
orchestrates chunks, storage and the gate on top of them). Nothing is imported here: a module
that needs none of the heavy ones (the CLI starting its workers, tolerance.campaign.workers)
imports only what it names."""
