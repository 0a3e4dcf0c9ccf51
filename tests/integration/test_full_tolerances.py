"""The full-tolerance campaign (every vehicle its own mass properties, aerodynamic scales and
entry, so its own trajectory): each sample re-flown alone gives its row of samples.parquet,
for every model; and a draw that leaves its field's range stops the run with its sample id."""

import json
import warnings

import numpy as np
import pandas as pd
import pytest

from tolerance.campaign.runner import run_campaign
from tolerance.cli import main
from tolerance.models import get_model, model_names
from tolerance.models.batch import make_batch
from tolerance.specs import support
from tolerance.models.campaigns import load_campaign
from tolerance.specs.campaign import SEED_BLOCK
from tolerance.specs.support import SupportWarning
from tolerance.specs.loading import SpecError

from ..conftest import CONFIGS

FULL = CONFIGS / "full-tolerances.yaml"
# Vehicles re-flown alone per model: many for the cheap ones, few for the 6-DOF; the models that
# run outside simulations (JSBSim, a user's command: cost 10,000 and more) have their own tests.
SLOW = 10_000


def _reflown(name: str) -> int:
    if name == "external":
        return 0
    try:
        cost = get_model(name).cost
    except SpecError:  # an optional extra that is not installed (jsbsim): slow anyway, its own tests skip
        return 0
    return 0 if cost >= SLOW else (50 if cost < 100 else 3)


REFLOWN = {name: _reflown(name) for name in model_names() if _reflown(name)}


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("full") / "run"
    with warnings.catch_warnings():  # its crossings (lognormal inertias 50 sigma apart...) all below 1e-20
        warnings.simplefilter("error", SupportWarning)
        campaign, vehicle = load_campaign(FULL, [f"samples={SEED_BLOCK}", f"chunk_size={SEED_BLOCK}"])
        manifest = run_campaign(campaign, vehicle, out, progress=False)
    return campaign, vehicle, manifest, pd.read_parquet(out / "samples.parquet")


def test_the_shipped_full_tolerance_campaign_runs(full_run):
    campaign, _, manifest, samples = full_run
    assert manifest["status"] == "complete" and len(samples) == SEED_BLOCK
    assert samples["entry.velocity_ft_s"].nunique() == SEED_BLOCK  # every vehicle its own entry
    assert {"aero.scale.cma", "mass.roll_inertia_slug_ft2"} <= set(campaign.perturbed_fields)


@pytest.mark.parametrize("model", list(REFLOWN))
def test_a_sample_flown_alone_gives_its_row(full_run, model):
    """Random samples re-flown one at a time with their sampled values (as `simulate --set`
    would) give the class and the roll-rate change at max q of the batch they were run in:
    for the campaign's screen its row of samples.parquet, for the others their batch outcome."""
    campaign, vehicle, _, samples = full_run
    rows = np.random.default_rng(5).choice(len(samples), REFLOWN[model], replace=False)
    columns = {f: samples[f].to_numpy()[rows] for f in campaign.perturbed_fields}
    chosen = get_model(model)
    screened = model == campaign.models.screen
    batch = samples.iloc[rows].reset_index(drop=True) if screened else chosen.outcomes(make_batch(vehicle, columns))
    for i in range(rows.size):
        _, alone = chosen.simulate(make_batch(vehicle, {f: values[i : i + 1] for f, values in columns.items()}))
        assert alone["roll_class"] == batch["roll_class"].iloc[i]
        assert alone["delta_p_max_q_rad_s"] == pytest.approx(batch["delta_p_max_q_rad_s"].iloc[i], rel=1e-9, abs=1e-12)


def test_simulate_with_the_sampled_values_as_set_overrides(full_run, capsys):
    """The command line's way: `tolerance simulate` with the campaign's `set` and a sample's
    values as --set."""
    campaign, _, _, samples = full_run
    row = samples.iloc[17]
    sets = [f"--set={f}={v!r}" for f, v in campaign.set.items()] + [f"--set={f}={float(row[f])!r}" for f in campaign.perturbed_fields]
    assert main(["simulate", str(CONFIGS / "reference-1969-mach.yaml"), *sets, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["roll_class"] == row["roll_class"]
    assert out["delta_p_max_q_rad_s"] == pytest.approx(row["delta_p_max_q_rad_s"], rel=1e-9)


def test_a_draw_outside_its_field_stops_the_run_with_its_sample_id(tmp_path, monkeypatch, capsys):
    """With the 8-sigma rule relaxed (so that a wide normal on the mass is accepted), the first
    negative mass drawn stops the run: exit 2, naming the sample and the field."""
    monkeypatch.setattr(support, "LOG_CROSSING", 0.0)
    out = tmp_path / "run"
    code = main(["run", str(FULL), "--out", str(out), f"--samples={SEED_BLOCK}", f"--set=chunk_size={SEED_BLOCK}",
                 "--set=tolerances.mass.mass_slug={dist: normal, mean: 2.7, std: 1.0}"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "sample " in err and "`mass.mass_slug`" in err and "outside its range" in err
