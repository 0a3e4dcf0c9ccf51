"""What a campaign will cost, estimated before any work starts, and the refusal of one that
would need more memory than the machine has.

The estimate follows what the run holds at once (tolerance.campaign.runner):

- each worker: its chunk's flight conditions, one row per distinct trajectory (all vehicles
  share one unless a trajectory field is perturbed, then up to MAX_TRAJECTORIES at a time),
  each numerics.max_time_s / (numerics.roll_step_s / 2) + 1 samples of TRAJECTORY_BYTES; its
  chunk's columns; and the interpreter with its libraries (WORKER_BASE_BYTES);
- the truth runs' flight conditions, in pieces of TRUTH_PIECE vehicles, one trajectory each
  at worst;
- the aggregation: the whole sample table in memory (AGGREGATION_COPIES copies of its
  columns) and every probability table's cells;
- with each trajectory, its atmosphere tabulated every 10 ft from below the ground to above
  the entry (ATMOSPHERE_POINT_BYTES a point).

A single vehicle (`simulate`, `critical`, `bench`) needs one trajectory, its history
(HISTORY_BYTES a roll step, the 6-DOF's being the larger) and its batch's vehicles.

The limit is the memory the system reports available (MemAvailable of /proc/meminfo, else the
free physical pages) when the run is checked. It is meant to refuse what cannot run (a roll
step of 1e-7 s, 10^12 samples, 10^9 bins), not to predict peak memory closely.
"""

from __future__ import annotations

import os

from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.fields import MAX_TRAJECTORIES, shares_trajectory
from tolerance.specs.loading import SpecError
from tolerance.specs.methods import method_of
from tolerance.specs.vehicle import VehicleConfig

GIB = 2.0**30
# Point-mass state (5 floats) and the flight conditions derived from it (q, Mach, 5 coefficient
# histories), with a regrouped copy when vehicles share the point mass but not the aero table.
TRAJECTORY_BYTES = 2 * 12 * 8
# A chunk's sampled and outcome columns, per vehicle, with the batch's copy of every field.
VEHICLE_BYTES = 60 * 8
WORKER_BASE_BYTES = 300 * 2**20  # numpy, numba, pandas, pyarrow and the compiled kernels
TRUTH_PIECE = 128  # tolerance.campaign.runner.TRUTH_PIECE
# The sample table (read whole from samples.parquet), the decoding buffers, the tables' codes.
AGGREGATION_COPIES = 4
OUTCOME_COLUMNS = 12  # tolerance.models.outcome.outcome_table
ATMOSPHERE_STEP_FT = 10.0  # tolerance.physics.atmosphere.tabulate_atmosphere
ATMOSPHERE_MARGIN_FT = 20000.0  # tolerance.physics.trajectory.TABLE_MARGIN_FT, below and above
ATMOSPHERE_POINT_BYTES = 16 * 8  # altitude, density, sound speed and the temporaries of computing them
HISTORY_BYTES = 64 * 8  # a 6-DOF history row (state, auxiliaries, p_cr) per roll step, and its table
TABLE_COLUMNS = 4 * (1 + 6) + 4  # n, p and bounds of lock-in and of each class; bin edges


def available_memory_bytes() -> float:
    """Memory the system can give a new process now, bytes."""
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES"))


def _trajectory_bytes(vehicle: VehicleConfig, top_altitude_ft: float | None) -> tuple[float, float]:
    """(samples of one trajectory, bytes of one trajectory with its atmosphere table)."""
    numerics = vehicle.numerics
    samples = numerics.max_time_s / (0.5 * numerics.roll_step_s) + 1
    top = vehicle.entry.altitude_ft if top_altitude_ft is None else top_altitude_ft
    points = (top + 2 * ATMOSPHERE_MARGIN_FT) / ATMOSPHERE_STEP_FT
    return samples, samples * TRAJECTORY_BYTES + points * ATMOSPHERE_POINT_BYTES


def memory_estimate(
    campaign: CampaignSpec, vehicle: VehicleConfig, jobs: int = 1, *, top_altitude_ft: float | None = None
) -> dict[str, float]:
    """Bytes the run needs at its peak, by phase: `chunks` (all `jobs` workers at once),
    `truth`, `aggregation`, and `peak` (the largest), with the numbers they come from.
    top_altitude_ft : the highest entry altitude a vehicle can have (default: the vehicle's)."""
    samples_per_trajectory, trajectory = _trajectory_bytes(vehicle, top_altitude_ft)
    method = method_of(campaign)
    held, chunk = method.held_runs(campaign), method.batch_runs(campaign)
    per_vehicle_trajectory = not shares_trajectory(campaign.perturbed_fields)
    trajectories = 1
    if per_vehicle_trajectory:
        trajectories = min(chunk, MAX_TRAJECTORIES)
    worker = WORKER_BASE_BYTES + trajectories * trajectory + chunk * VEHICLE_BYTES
    truth_runs = campaign.models.truth_budget if method.truth_model(campaign) else 0  # importance sampling runs none
    truth_trajectories = min(truth_runs, TRUTH_PIECE) if per_vehicle_trajectory else min(truth_runs, 1)
    columns = len(campaign.sampled_columns) + OUTCOME_COLUMNS
    cells = sum(t.bins ** len(t.by) + len(t.by) * (t.bins + 1) for t in campaign.tables) + 1
    phases = {
        "chunks": max(1, jobs) * worker,
        "truth": max(1, jobs) * (WORKER_BASE_BYTES + truth_trajectories * trajectory),
        "aggregation": WORKER_BASE_BYTES + AGGREGATION_COPIES * held * columns * 8 + cells * TABLE_COLUMNS * 8,
    }
    return {**phases, "peak": max(phases.values()), "samples_per_trajectory": samples_per_trajectory,
            "trajectories_per_worker": trajectories,
            "top_altitude_ft": vehicle.entry.altitude_ft if top_altitude_ft is None else top_altitude_ft}  # fmt: skip


def check_runs_memory(what: str, runs: int, columns: int, hint: str, *, limit: float | None = None) -> None:
    """SpecError when `runs` model runs held at once, each its `columns` and a vehicle's batch,
    would need more than `limit` bytes (default: the memory available): a study's size
    (sensitivity's Sobol' design) checked before any run."""
    limit = available_memory_bytes() if limit is None else limit
    need = WORKER_BASE_BYTES + runs * (VEHICLE_BYTES + AGGREGATION_COPIES * (columns + OUTCOME_COLUMNS) * 8)
    if need > limit:
        raise _too_big(what, need, limit, f"{runs:,} model runs held at once: {hint}")


def check_memory(
    campaign: CampaignSpec, vehicle: VehicleConfig, jobs: int = 1, *, limit: float | None = None,
    top_altitude_ft: float | None = None,
) -> None:  # fmt: skip
    """SpecError with the estimate when the run would need more than `limit` bytes (default:
    the memory available now)."""
    limit = available_memory_bytes() if limit is None else limit
    need = memory_estimate(campaign, vehicle, jobs, top_altitude_ft=top_altitude_ft)
    if need["peak"] <= limit:
        return
    phase = max(("chunks", "truth", "aggregation"), key=need.get)
    numerics = vehicle.numerics
    why = {
        "chunks": f"{jobs} worker(s), each with {need['trajectories_per_worker']:,} trajectories of "
        f"{need['samples_per_trajectory']:,.0f} samples (numerics.max_time_s = {numerics.max_time_s:g} s at half "
        f"of numerics.roll_step_s = {numerics.roll_step_s:g} s) and an atmosphere table to {need['top_altitude_ft']:g} ft, "
        f"for chunks of {min(campaign.chunk_size, campaign.samples):,} vehicles: use a larger roll step, a shorter "
        "max_time_s, a lower entry.altitude_ft, fewer --jobs or a smaller chunk_size",
        "truth": f"the {campaign.models.truth} truth runs, pieces of up to {TRUTH_PIECE} vehicles each with its own "
        f"trajectory of {need['samples_per_trajectory']:,.0f} samples: use a larger numerics.roll_step_s or fewer --jobs",
        "aggregation": f"the sample table of {method_of(campaign).held_runs(campaign):,} vehicles and the probability tables' cells, held in "
        "memory to aggregate them: use fewer samples (importance: fewer runs_per_level, max_levels or final_runs) or fewer table bins",
    }[phase]
    raise _too_big("the campaign", need["peak"], limit, why)


def check_vehicle_memory(vehicle: VehicleConfig, vehicles: int = 1, *, limit: float | None = None) -> None:
    """SpecError with the estimate when a batch of `vehicles` on the vehicle's trajectory, with
    one vehicle's history, would need more than `limit` bytes (default: the memory available)."""
    limit = available_memory_bytes() if limit is None else limit
    samples, trajectory = _trajectory_bytes(vehicle, None)
    need = WORKER_BASE_BYTES + trajectory + samples / 2 * HISTORY_BYTES + vehicles * VEHICLE_BYTES
    if need > limit:
        numerics = vehicle.numerics
        raise _too_big(f"vehicle {vehicle.name!r}", need, limit,
                       f"{vehicles:,} vehicle(s) on a trajectory of {samples:,.0f} samples (numerics.max_time_s = "
                       f"{numerics.max_time_s:g} s at half of numerics.roll_step_s = {numerics.roll_step_s:g} s) from "
                       f"entry.altitude_ft = {vehicle.entry.altitude_ft:g}: use fewer vehicles, a larger roll step, a "
                       "shorter max_time_s or a lower entry")  # fmt: skip


def _too_big(what: str, need: float, limit: float, why: str) -> SpecError:
    return SpecError(
        f"{what} would need about {need / GIB:,.3g} GiB of memory, more than the {limit / GIB:,.3g} GiB this "
        f"machine has available: {why}"
    )
