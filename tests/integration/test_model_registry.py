"""A fourth model registered at run time, from this file alone: it appears in the CLI's
`--model` choices and runs through `simulate`, `critical` and a small campaign."""

from dataclasses import dataclass

import numpy as np
import pandas as pd
import pytest

from tolerance.campaign import runner
from tolerance.cli import build_parser
from tolerance.models import model_names, register, unregister
from tolerance.models.batch import Batch, make_batch, roll_vehicles
from tolerance.models.represented import EVERY_FIELD
from tolerance.models.outcome import outcome_table
from tolerance.physics.observe import RollResult
from tolerance.models.campaigns import load_campaign
from tolerance.specs.campaign import SEED_BLOCK

from .test_campaign import write_campaign
from .test_cli import HISTORY_COLUMNS, REF, one_json, run

STUB_CN0 = 4e-4  # offset-frame C_n0 at and above which the stub rides the resonance
STUB_PCR = 40.0


@dataclass(frozen=True)
class StubModel:
    """Locks in exactly when the offset-frame C_n0 reaches STUB_CN0; else never meets p_cr."""

    name: str = "stub"
    label: str = "stub"
    cost: float = 0.1
    bench_size: int = 10
    bench_unit: str = "vehicles"
    represents: tuple[str, ...] = EVERY_FIELD

    def outcomes(self, batch: Batch, flight=None) -> pd.DataFrame:
        held = roll_vehicles(batch).cn0 >= STUB_CN0
        p0, n = batch["entry.roll_rate_rad_s"], batch.n
        result = RollResult(step_s=0.1, first_resonance_s=np.where(held, 20.0, np.nan), dwell_s=np.where(held, 15.0, 0.0),
                            min_ratio=np.where(held, 1.0, np.abs(p0) / STUB_PCR), sign_change=np.zeros(n, dtype=bool),
                            p_max_q_rad_s=np.where(held, STUB_PCR, p0), p_cr_max_q_rad_s=np.full(n, STUB_PCR),
                            max_load_factor_g=np.zeros(n), t_max_q_s=np.full(n, 35.0), p_history=None)  # fmt: skip
        return outcome_table(batch, result)

    def simulate(self, batch: Batch, index: int = 0):
        outcome = self.outcomes(batch.take(np.array([index]))).iloc[0]
        t = np.arange(0.0, 40.0, 0.1)
        history = pd.DataFrame({name: np.zeros_like(t) for name in HISTORY_COLUMNS})
        history["t_s"], history["p_rad_s"], history["p_cr_rad_s"] = t, outcome["p_max_q_rad_s"], STUB_PCR
        return history, outcome


@pytest.fixture
def stub():
    register(StubModel())
    yield "stub"
    unregister("stub")


def test_the_stub_is_a_model_choice_of_every_command(stub):
    assert stub in model_names() and "linear" in model_names()
    parser = build_parser()
    for command in (["simulate", REF], ["critical", REF, "--plane", "in"], ["bench"]):
        assert parser.parse_args([*command, "--model", stub]).model == stub


def test_the_stub_simulates_and_finds_its_critical_asymmetry(stub, capsys):
    code, out, _ = run(capsys, "simulate", REF, "--model", stub, "--json", "--set", f"asymmetry.cn0={2 * STUB_CN0}")
    assert code == 0 and one_json(out)["model"] == stub and one_json(out)["roll_class"] == "persistent_lockin"
    code, out, _ = run(capsys, "critical", REF, "--plane", "in", "--model", stub, "--json")
    found = one_json(out)
    assert code == 0 and found["model"] == stub
    assert found["simulated"] == pytest.approx(STUB_CN0, rel=2e-4)


def test_the_stub_runs_a_campaign(stub, tmp_path):
    """The campaign's screen model is looked up in the registry: with the stub as the screen,
    every sample is the stub's (one worker, so that the registration made here is seen)."""
    path = write_campaign(tmp_path, samples=SEED_BLOCK, chunk_size=SEED_BLOCK, models={"screen": stub, "truth": None})
    campaign, vehicle = load_campaign(path, [])
    runner.run_campaign(campaign, vehicle, tmp_path / "run", jobs=1, progress=False)
    samples = pd.read_parquet(tmp_path / "run" / "samples.parquet")
    batch = make_batch(vehicle, {f: samples[f].to_numpy() for f in campaign.perturbed_fields})
    expected = roll_vehicles(batch).cn0 >= STUB_CN0
    assert np.array_equal(samples["locked_in"].to_numpy(), expected) and 0 < expected.sum() < expected.size
