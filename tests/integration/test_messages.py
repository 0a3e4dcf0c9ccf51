"""Messages a new user meets first: close matches for a mistyped key or `--set` path (campaign
and vehicle, at any depth), a campaign given where a vehicle is expected and the reverse in one
line, a JSON error object from `--json` on exit 2, and every example of `--help` working as written."""

import json
import re
from pathlib import Path

import pytest
import yaml

from tolerance.campaign.design import check_range, parse_variable
from tolerance.campaign.widths import resolve
from tolerance.cli import main
from tolerance.parser import build_parser
from tolerance.models.campaigns import load_campaign
from tolerance.specs.loading import SpecError, load
from tolerance.specs.vehicle import VehicleConfig

REPO = Path(__file__).resolve().parents[2]
BASELINE = REPO / "configs" / "baseline-tolerances.yaml"
REFERENCE = REPO / "configs" / "reference-1969.yaml"


def error(capsys, *argv: str) -> str:
    """The one line a failing command prints on stderr (exit 2)."""
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "Traceback" not in err
    return err


@pytest.mark.parametrize(("path", "meant"), [
    ("tolerances.asymmetry.cn0.stdd=1", "tolerances.asymmetry.cn0.std"),
    ("tolerances.asymmetry.cg_offset.radius.scael=1", "tolerances.asymmetry.cg_offset.radius.scale"),
    ("gate.confidense=0.9", "gate.confidence"),
    ("models.truht=sixdof", "models.truth"),
    ("sampels=10", "samples"),
    ("tables=[{by: asymmetry.cn0, binz: 3}]", "tables.0.bins"),
])  # fmt: skip
def test_a_mistyped_campaign_path_gets_its_close_match(capsys, path, meant):
    assert f"did you mean `{meant}`" in error(capsys, "validate", BASELINE, "--set", path)


@pytest.mark.parametrize(("path", "meant"), [
    ("asymmetry.cn00=0", "asymmetry.cn0"),
    ("mass.mass_slg=3", "mass.mass_slug"),
    ("massa.mass_slug=3", "mass"),
    ("aero.table.0.caa=0.1", "aero.table.0.ca"),
    ("atmosphere={model: exponential, scale_heigth_ft: 1}", "atmosphere.scale_height_ft"),
])  # fmt: skip
def test_a_mistyped_vehicle_path_gets_its_close_match(capsys, path, meant):
    for command in (["validate"], ["simulate"], ["critical", "--plane", "in"]):
        assert f"did you mean `{meant}`" in error(capsys, command[0], REFERENCE, *command[1:], "--set", path)


def test_a_mistyped_top_level_key_in_a_file_gets_its_close_match(tmp_path, capsys):
    campaign = yaml.safe_load(BASELINE.read_text())
    campaign["sampels"] = campaign.pop("samples")
    campaign["vehicle"] = str(REFERENCE)
    (tmp_path / "campaign.yaml").write_text(yaml.safe_dump(campaign))
    assert "`sampels` is not a known field; did you mean `samples`" in error(capsys, "run", tmp_path / "campaign.yaml")
    vehicle = yaml.safe_load(REFERENCE.read_text())
    vehicle["asymetry"] = vehicle.pop("asymmetry")
    (tmp_path / "vehicle.yaml").write_text(yaml.safe_dump(vehicle))
    assert "`asymetry` is not a known field; did you mean `asymmetry`" in error(capsys, "simulate", tmp_path / "vehicle.yaml")


def test_a_vehicle_field_set_on_a_campaign_names_the_campaigns_two_ways(capsys):
    err = error(capsys, "run", BASELINE, "--set", "asymmetry.cn0=0.0003", "--dry-run")
    assert "`asymmetry.cn0` is a field of the vehicle, not of the campaign" in err
    assert "--set set.asymmetry.cn0=0.0003" in err and "`tolerances.asymmetry.cn0`" in err


@pytest.mark.parametrize("command", [["simulate"], ["critical", "--plane", "in"]])
def test_a_campaign_where_a_vehicle_is_expected_is_said_in_one_line(capsys, command):
    err = error(capsys, command[0], BASELINE, *command[1:])
    assert "is a campaign file, not a vehicle config" in err and "reference-1969.yaml" in err and "tolerance run" in err


@pytest.mark.parametrize("command", [["run"], ["run", "--dry-run"], ["allocate", "--target", "1e-3"], ["sensitivity"],
                                     ["design", "--vary", "entry.roll_rate_rad_s=5:60"]])  # fmt: skip
def test_a_vehicle_where_a_campaign_is_expected_is_said_in_one_line(capsys, command, tmp_path):
    err = error(capsys, command[0], REFERENCE, *command[1:], "--out", tmp_path / "never")
    assert "is a vehicle config, not a campaign" in err and "tolerance simulate" in err
    assert not (tmp_path / "never").exists()


@pytest.mark.parametrize("argv", [["gate", "{missing}"], ["gate", "{missing}", "--junit", "{missing}/x.xml"],
                                  ["report", "{missing}"], ["validate", "{missing}"], ["run", "{missing}"]])  # fmt: skip
def test_json_commands_print_a_json_error_object_on_exit_2(capsys, tmp_path, argv):
    missing = tmp_path / "nowhere"
    assert main([a.format(missing=missing) for a in argv] + ["--json"]) == 2
    out, err = capsys.readouterr()
    payload = json.loads(out)
    assert payload["exit_code"] == 2 and payload["command"] == argv[0]
    assert err.strip() == f"tolerance {argv[0]}: error: {payload['error']}"


def help_examples() -> list[tuple[str, str, str]]:
    """(command, option, example) of every example in the help of every command's options: the
    PATH=VALUE texts of --set, the first word after `e.g.` of the others."""
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    found = []
    for name, parser in sub.choices.items():
        for action in parser._actions:
            text = action.help or ""
            if action.dest == "set":
                found += [(name, "set", e) for e in re.findall(r"[\w.]+=[^\s,;()]+", text)]
            else:
                found += [(name, action.dest, e.rstrip(",")) for e in re.findall(r"e\.g\. (\S+)", text)]
    return found


EXAMPLES = help_examples()


def test_the_help_has_examples_of_set_for_campaigns_and_vehicles():
    sets = {(command, example) for command, option, example in EXAMPLES if option == "set"}
    assert ("run", "tolerances.asymmetry.cn0.std=0.0002") in sets and ("simulate", "asymmetry.cn0=0.0003") in sets
    assert ("validate", "samples=10000") in sets and ("validate", "asymmetry.cn0=0.0003") in sets
    assert ("run", "asymmetry.cn0=0.0003") not in sets  # fails on every campaign (`set.` or `tolerances.` it is)


def _works(load_it) -> bool:
    try:
        load_it()
    except SpecError:
        return False
    return True


@pytest.mark.parametrize(("command", "option", "example"), EXAMPLES, ids=str)
def test_every_help_example_works_as_written(command, option, example):
    if option == "set":
        on_vehicle = _works(lambda: load(VehicleConfig, REFERENCE, [example]))
        on_campaign = _works(lambda: load_campaign(BASELINE, [example]))
        assert on_vehicle != on_campaign  # for one kind of file, and refused by the other
        if command != "validate":  # which reads either
            assert on_campaign == (command in ("run", "allocate", "sensitivity", "design"))
    elif option == "config":
        assert (REPO / example).is_file()
    elif option == "scale":
        assert resolve(load_campaign(BASELINE)[0], example) == ("asymmetry.cn0", ("std",))  # a width path of the campaign
    elif option in ("vary", "tie"):  # a design variable of the campaign's vehicle, and a tie to one
        variable = parse_variable(example) if option == "vary" else parse_variable(
            f"{example.partition('*')[2]}=0:0.002", [example])
        check_range(load_campaign(BASELINE)[1], variable)
        assert option == "vary" or variable.ties
    elif option == "scheduler":
        assert re.fullmatch(r"tcp://[\w.-]+:\d+", example)
    else:
        pytest.fail(f"an example of {command} --{option} that no test runs: {example!r}")
