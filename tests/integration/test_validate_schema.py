"""`tolerance validate` on vehicle and campaign files, and `tolerance schema` as a JSON Schema
an editor can use: every shipped config validates against it."""

from __future__ import annotations

import json

import jsonschema
import pytest
import yaml

from tolerance.api import JSON_SCHEMA_DIALECT

from ..conftest import CONFIGS
from .test_cli import assert_user_error, one_json, run

SHIPPED = sorted(CONFIGS.glob("*.yaml"))
CAMPAIGNS = [p for p in SHIPPED if "tolerances" in yaml.safe_load(p.read_text())]
VEHICLES = [p for p in SHIPPED if p not in CAMPAIGNS]
BASELINE = CONFIGS / "baseline-tolerances.yaml"


def test_both_kinds_are_shipped():
    assert len(CAMPAIGNS) >= 2 and len(VEHICLES) >= 2


@pytest.mark.parametrize("path", SHIPPED, ids=[p.name for p in SHIPPED])
def test_every_shipped_config_validates(capsys, path):
    code, out, err = run(capsys, "validate", path, "--json")
    assert code == 0 and err == ""
    payload = one_json(out)
    raw = yaml.safe_load(path.read_text())
    assert payload["valid"] is True and payload["name"] == raw["name"]
    assert payload["kind"] == ("campaign" if path in CAMPAIGNS else "vehicle")


@pytest.mark.parametrize("path", CAMPAIGNS, ids=[p.name for p in CAMPAIGNS])
def test_a_campaign_shows_its_samples_tolerances_and_vehicle(capsys, path):
    raw = yaml.safe_load(path.read_text())
    vehicle = yaml.safe_load((path.parent / raw["vehicle"]).read_text())
    code, out, _ = run(capsys, "validate", path, "--json")
    payload = one_json(out)
    assert payload["samples"] == raw["samples"] and isinstance(payload["samples"], int)
    assert list(payload["tolerances"]) == list(raw["tolerances"])
    for key, rule in raw["tolerances"].items():
        assert payload["tolerances"][key].items() >= rule.items()  # the file's parameters, defaults added
    assert payload["vehicle"]["name"] == vehicle["name"]
    assert (CONFIGS / raw["vehicle"]).samefile(payload["vehicle"]["config"])
    assert payload["vehicle"]["set"] == raw.get("set", {})

    code, out, _ = run(capsys, "validate", path)
    assert code == 0
    first, *rest = out.splitlines()
    assert first == f"{path}: valid campaign ({raw['name']})"
    text = "\n".join(rest)
    assert f"{raw['samples']:,} samples" in text and vehicle["name"] in text
    for key, rule in raw["tolerances"].items():
        assert f"    {key}: {rule['dist']}(" in text


def test_validate_applies_set_overrides_to_a_campaign(capsys):
    code, out, _ = run(capsys, "validate", BASELINE, "--json", "--set", "samples=4096",
                       "--set", "tolerances.asymmetry.cn0.std=0.0002")  # fmt: skip
    payload = one_json(out)
    assert code == 0 and payload["samples"] == 4096
    assert payload["tolerances"]["asymmetry.cn0"]["std"] == 0.0002


def _broken(tmp_path, change) -> str:
    raw = yaml.safe_load(BASELINE.read_text())
    raw["vehicle"] = str(CONFIGS / raw["vehicle"])
    change(raw)
    path = tmp_path / "broken-campaign.yaml"
    path.write_text(yaml.safe_dump(raw))
    return str(path)


BROKEN = [
    # (what is changed, the names the one-paragraph message must contain)
    (lambda c: c.update(samples=-5), ["samples"]),
    (lambda c: c.pop("seed"), ["`seed` is required but missing"]),
    (lambda c: c["tolerances"]["asymmetry.cn0"].update(dist="nromal"), ["tolerances.asymmetry.cn0.dist", "`normal`"]),
    (lambda c: c["tolerances"].update({"asymmetry.cn1": {"dist": "fixed", "value": 0}}), ["tolerances.asymmetry.cn1", "`asymmetry.cn0`"]),
    (lambda c: c["tolerances"].update({"mass.mass_slug": {"dist": "normal", "mean": 2.7, "std": 0.5}}), ["tolerances.mass.mass_slug", "lognormal"]),
    (lambda c: c.update(vehicle="no-such-vehicle.yaml"), ["no-such-vehicle.yaml", "cannot read"]),
    (lambda c: c.update(set={"mass.mass_slug": -1.0}), ["mass.mass_slug"]),  # the resolved vehicle is checked
    (lambda c: c.update(models={"screen": "analytical", "truth": "sixdof", "truth_samples": 10**6}), ["models", "truth_samples"]),
]


@pytest.mark.parametrize("change,names", BROKEN, ids=[str(i) for i in range(len(BROKEN))])
def test_a_broken_campaign_exits_2_naming_the_field(capsys, tmp_path, change, names):
    path = _broken(tmp_path, change)
    before = sorted(tmp_path.iterdir())
    assert_user_error(*run(capsys, "validate", path), "validate", *names)
    assert sorted(tmp_path.iterdir()) == before  # nothing written


# --------------------------------------------------------------------------- schema


def _schema(capsys, *which: str) -> dict:
    code, out, err = run(capsys, "schema", *which)
    assert code == 0 and err == ""
    return json.loads(out)


def test_schema_defaults_to_the_campaign(capsys):
    schema = _schema(capsys)
    assert schema == _schema(capsys, "campaign")
    assert schema["title"] == "CampaignSpec" and "tolerances" in schema["properties"]
    assert schema["$schema"] == JSON_SCHEMA_DIALECT


@pytest.mark.parametrize("which", ["campaign", "vehicle"])
def test_schema_is_a_valid_json_schema(capsys, which):
    schema = _schema(capsys, which)
    validator = jsonschema.validators.validator_for(schema)
    assert validator is jsonschema.Draft202012Validator  # read from $schema
    validator.check_schema(schema)


@pytest.mark.parametrize("path", SHIPPED, ids=[p.name for p in SHIPPED])
def test_every_shipped_config_passes_its_schema(capsys, path):
    schema = _schema(capsys, "campaign" if path in CAMPAIGNS else "vehicle")
    jsonschema.Draft202012Validator(schema).validate(yaml.safe_load(path.read_text()))


@pytest.mark.parametrize(
    "change",
    [
        lambda c: c["tolerances"]["asymmetry.cn0"].update(dist="nromal"),
        lambda c: c["tolerances"]["asymmetry.cn0"].update(sdt=1),
        lambda c: c.pop("samples"),
        lambda c: c["tolerances"]["asymmetry.cg_offset"]["radius"].update(scale=-1),
    ],
)
def test_the_schema_flags_what_validate_refuses(capsys, tmp_path, change):
    schema = _schema(capsys, "campaign")
    broken = yaml.safe_load(open(_broken(tmp_path, change)).read())
    assert not jsonschema.Draft202012Validator(schema).is_valid(broken)
    assert run(capsys, "validate", tmp_path / "broken-campaign.yaml")[0] == 2


def test_schema_json_is_one_line(capsys):
    code, out, _ = run(capsys, "schema", "vehicle", "--json")
    assert code == 0 and one_json(out)["title"] == "VehicleConfig"
