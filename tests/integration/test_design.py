"""`tolerance design` end to end on the baseline campaign at small sizes: the spin-up trade of the
paper's passive technique (where lock-in peaks, both ends safe, a direct run agreeing), common
random numbers on real vehicles, the folder it writes, and its refusals."""

import json
from pathlib import Path

import pandas as pd
import pytest

from tolerance.cli import main

BASELINE = Path(__file__).resolve().parents[2] / "configs" / "baseline-tolerances.yaml"
SCREEN_ONLY = ["--set", "models.screen=linear", "--set", "models.truth=null"]


@pytest.fixture(scope="module")
def spin_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("design") / "spin"
    argv = ["design", str(BASELINE), "--vary", "entry.roll_rate_rad_s=5:60", "--points", "12", "--samples", "8192",
            *SCREEN_ONLY, "--out", str(out), "--json"]  # fmt: skip
    return out, argv


def test_the_spin_up_trade(spin_study, capsys):
    out, argv = spin_study
    assert main(argv) == 0
    study = json.loads(capsys.readouterr().out)
    assert study["model"] == "linear" and len(study["points"]) == 12
    rates = [p["values"]["entry.roll_rate_rad_s"] for p in study["points"]]
    p = [pt["p_lockin"] for pt in study["points"]]
    peak = max(range(12), key=p.__getitem__)
    assert p[peak] >= 0.3 and 33 <= rates[peak] <= 48
    assert p[0] <= 0.02 and p[-1] <= 0.02
    assert study["best"]["values"]["entry.roll_rate_rad_s"] in (rates[0], rates[-1])
    # the folder: every point a complete run, the summary's table and figures
    for name in ("points.csv", "design.png", "spin.png", "report.json"):
        assert (out / "summary" / name).is_file()
    table = pd.read_csv(out / "summary" / "points.csv")
    assert list(table["entry.roll_rate_rad_s"]) == rates
    # a direct run at the peak agrees within the joint bounds
    direct = _direct_run(out.parent / "direct", rates[peak])
    assert direct["ci_low"] <= study["points"][peak]["ci_high"] and study["points"][peak]["ci_low"] <= direct["ci_high"]
    # a second call recomputes nothing: every point's run is complete
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["points"] == study["points"]


def _direct_run(out: Path, rate: float) -> dict:
    from tolerance.campaign.runner import run_campaign
    from tolerance.models.campaigns import load_campaign

    campaign, vehicle = load_campaign(BASELINE, [
        "samples=8192", "models.truth=null", "seed=99", f"set.entry.roll_rate_rad_s={rate}",
        f"tolerances.entry.roll_rate_rad_s={{dist: truncnormal, mean: {rate}, std: 1.0, low: {rate - 4.56}, high: {rate + 5.44}}}"])  # fmt: skip
    return run_campaign(campaign, vehicle, out, progress=False)["lockin"]


def test_common_random_numbers_on_real_vehicles(tmp_path, capsys):
    """Adjacent spin-up rates: the paired bound on the change of P(bad) is > 3x narrower than
    the interval from the two points' separate bounds."""
    argv = ["design", str(BASELINE), "--vary", "entry.roll_rate_rad_s=12:13", "--points", "2", "--samples", "8192",
            *SCREEN_ONLY, "--out", str(tmp_path / "crn"), "--json"]  # fmt: skip
    assert main(argv) == 0
    a, b = json.loads(capsys.readouterr().out)["points"]
    joint = (b["p_bad_ci_high"] - a["p_bad_ci_low"]) - (b["p_bad_ci_low"] - a["p_bad_ci_high"])
    for point in (a, b):  # each point's change against the same baseline vehicles
        delta = point["delta_vs_base"]
        assert delta["ci_high"] - delta["ci_low"] < joint / 3


@pytest.mark.parametrize("extra, message", [
    (["--vary", "name=1:2"], "not a numeric field"),
    (["--vary", "mass.mass_slug=-1:2"], "outside its range"),
    (["--vary", "asymmetry.cg_offset_y_ft=0:0.001"], "polar tolerance"),
    (["--vary", "entry.roll_rate_rad_s=5:60", "--vary", "asymmetry.cn0=0:1e-4", "--vary", "asymmetry.cm0=0:1e-4"], "1 or 2"),
    (["--vary", "entry.roll_rate_rad_s=5:60", "--points", "1"], "--points"),
    (["--vary", "entry.roll_rate_rad_s=5:60", "--vary", "asymmetry.cn0=0:1e-4", "--refine"], "--refine"),
    (["--vary", "entry.roll_rate_rad_s=5:60", "--set", "method=importance"], "method: monte_carlo"),
])  # fmt: skip
def test_bad_design_input_exits_2(tmp_path, capsys, extra, message):
    code = main(["design", str(BASELINE), *extra, *SCREEN_ONLY, "--samples", "4096", "--out", str(tmp_path / "d")])
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err
    assert not (tmp_path / "d").exists()


def test_the_python_call_gives_the_commands_answer(tmp_path, capsys):
    from tolerance import api

    argv = ["entry.roll_rate_rad_s=10:20"]
    campaign = api.Campaign.from_yaml(BASELINE, {"models.truth": None, "models.screen": "linear"})
    study = api.design(campaign, argv, points=2, samples=4096, out=tmp_path / "api")
    assert main(["design", str(BASELINE), "--vary", argv[0], "--points", "2", "--samples", "4096", *SCREEN_ONLY,
                 "--out", str(tmp_path / "cli"), "--json"]) == 0  # fmt: skip
    printed = json.loads(capsys.readouterr().out)
    assert [p["p_bad"] for p in printed["points"]] == list(study.points["p_bad"])
    assert study.best.values == printed["best"]["values"] and printed["model"] == "linear"
