"""Benchmarks of batched runs: vehicles per second on this machine (not a test)."""

from __future__ import annotations

import time

import numba
import numpy as np

from tolerance import analytical
from tolerance.batch import flight_conditions, make_batch
from tolerance.specs.vehicle import VehicleConfig


def _random_asymmetries(n: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {"asymmetry.cn0": rng.normal(0.0, 3e-4, n), "asymmetry.cm0": rng.normal(0.0, 3e-4, n)}


def bench_analytical(config: VehicleConfig, sizes: list[int], repeats: int = 3, seed: int = 1) -> dict:
    """Time the analytical program on batches that share one trajectory (random trim moments).

    Per size: the best of `repeats` of the roll integration alone, and of the whole run with
    its one shared trajectory; compilation is excluded by a warm-up run."""
    rows = []
    for n in sizes:
        batch = make_batch(config, _random_asymmetries(n, seed))
        analytical.run(batch)  # warm-up: compile, caches
        traj_s, roll_s = np.inf, np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            flight = flight_conditions(batch)
            t1 = time.perf_counter()
            analytical.run(batch, flight=flight)
            t2 = time.perf_counter()
            traj_s, roll_s = min(traj_s, t1 - t0), min(roll_s, t2 - t1)
        rows.append(
            {
                "vehicles": n,
                "trajectory_s": traj_s,
                "roll_s": roll_s,
                "vehicles_per_s": n / (traj_s + roll_s),
                "roll_vehicles_per_s": n / roll_s,
            }
        )
    return {
        "roll_step_s": config.numerics.roll_step_s,
        "threads": numba.get_num_threads(),
        "analytical": rows,
        "analytical_vehicles_per_s": rows[-1]["vehicles_per_s"],
    }


def bench_sixdof(config: VehicleConfig, runs: int = 4, repeats: int = 3, seed: int = 1) -> dict:
    """6-DOF runs per second on one core (the shared point-mass trajectory excluded), and the
    cost of one 6-DOF run over one analytical run (both on one core, one vehicle)."""
    from tolerance import sixdof

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        batch = make_batch(config, _random_asymmetries(runs, seed))
        one = batch.take(np.arange(1))
        flight = flight_conditions(batch)
        sixdof.run(batch, flight=flight)
        analytical.run(one, flight=flight)
        six_s, ana_s = np.inf, np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            sixdof.run(batch, flight=flight)
            t1 = time.perf_counter()
            analytical.run(one, flight=flight)
            t2 = time.perf_counter()
            six_s, ana_s = min(six_s, (t1 - t0) / runs), min(ana_s, t2 - t1)
    finally:
        numba.set_num_threads(threads)
    return {
        "sixdof_step_s": config.numerics.sixdof_step_s,
        "sixdof_runs_per_s": 1.0 / six_s,
        "sixdof_ms_per_run": 1e3 * six_s,
        "analytical_ms_per_run": 1e3 * ana_s,
        "sixdof_over_analytical": six_s / ana_s,
    }
