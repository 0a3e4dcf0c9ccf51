"""What a user reads when a spec is wrong: an empty file, a mistyped or missing `dist` (or any
other tagged choice), and the schema descriptions that state the tolerance conventions."""

from __future__ import annotations

import json
import re
import typing

import pytest
from hypothesis import given
from hypothesis import strategies as st

from tolerance.models.campaigns import load_campaign
from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.tolerances import Tolerance
from tolerance.specs.loading import SpecError, build, read_yaml
from tolerance.specs.vehicle import VehicleConfig

from ..conftest import CONFIGS

REPO = CONFIGS.parent
BASELINE = CONFIGS / "baseline-tolerances.yaml"
# The `dist` names, read from the Tolerance union itself.
DISTS = [typing.get_args(m.model_fields["dist"].annotation)[0] for m in typing.get_args(typing.get_args(Tolerance)[0])]


def minimal_campaign(tolerances: dict) -> dict:
    return {"vehicle": "v.yaml", "samples": 10, "seed": 1, "tolerances": tolerances}


def message(data: dict) -> str:
    with pytest.raises(SpecError) as info:
        build(CampaignSpec, data, "campaign c.yaml")
    return str(info.value)


@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n", "---\n"])
def test_an_empty_file_says_so(tmp_path, text):
    path = tmp_path / "blank.yaml"
    path.write_text(text)
    with pytest.raises(SpecError) as info:
        read_yaml(path)
    assert "blank.yaml is empty" in str(info.value)
    assert "NoneType" not in str(info.value)


def test_a_dist_typo_names_the_key_and_the_close_match():
    text = message(minimal_campaign({"asymmetry.cn0": {"dist": "nromal", "mean": 0, "std": 1}}))
    assert "`tolerances.asymmetry.cn0.dist`: unknown dist 'nromal'; did you mean `normal`?" in text
    assert all(name in text for name in DISTS)  # the choices
    assert "Input tag" not in text and "expected tags" not in text  # not pydantic's wording


def test_a_typo_in_every_tolerance_is_one_short_message_each():
    keys = ["asymmetry.cn0", "asymmetry.cm0", "entry.roll_rate_rad_s"]
    text = message(minimal_campaign({k: {"dist": "normla", "mean": 0, "std": 1} for k in keys}))
    parts = text.removeprefix("invalid campaign c.yaml: ").split("; did you mean")
    assert len(parts) == len(keys) + 1  # one suggestion per tolerance, nothing repeated
    for key in keys:
        assert text.count(f"`tolerances.{key}.dist`") == 1


def test_a_nested_typo_names_the_nested_path():
    tolerance = {"dist": "polar", "radius": {"dist": "rayleihg", "scale": 0.001}}
    text = message(minimal_campaign({"asymmetry.cg_offset": tolerance}))
    assert "`tolerances.asymmetry.cg_offset.radius.dist`" in text and "did you mean `rayleigh`?" in text
    assert "polar" not in text.split("(one of:")[1]  # a radius cannot be polar: not offered


def test_a_missing_dist_is_a_missing_field():
    text = message(minimal_campaign({"asymmetry.cn0": {"mean": 0, "std": 1}}))
    assert "`tolerances.asymmetry.cn0.dist` is required but missing" in text


def test_no_close_match_lists_the_choices_only():
    text = message(minimal_campaign({"asymmetry.cn0": {"dist": "weibull"}}))
    assert "did you mean" not in text and "(one of: " + ", ".join(DISTS) + ")" in text


def test_the_same_wording_for_the_vehicle_choices():
    data = read_yaml(CONFIGS / "reference-1969.yaml")
    data["atmosphere"] = {"model": "us1967"}
    with pytest.raises(SpecError) as info:
        build(VehicleConfig, data, "config v.yaml")
    assert "`atmosphere.model`: unknown model 'us1967'; did you mean `us1976`?" in str(info.value)


def test_a_campaign_dist_typo_through_load_campaign():
    with pytest.raises(SpecError) as info:
        load_campaign(BASELINE, ["tolerances.asymmetry.cm0.dist=lognromal"])
    assert "`tolerances.asymmetry.cm0.dist`" in str(info.value) and "`lognormal`" in str(info.value)


def _adjacent_swaps(name: str) -> list[str]:
    return [name[:i] + name[i + 1] + name[i] + name[i + 2 :] for i in range(len(name) - 1) if name[i] != name[i + 1]]


@given(st.sampled_from(DISTS).flatmap(lambda d: st.tuples(st.just(d), st.sampled_from(_adjacent_swaps(d)))))
def test_any_swap_of_two_letters_is_recognised(pair):
    name, typo = pair
    text = message(minimal_campaign({"a.b": {"dist": typo}}))
    suggested = re.search(r"did you mean (.*)\?", text).group(1)
    assert f"`{name}`" in suggested


# ------------------------------------------------------------------ schema descriptions


def _descriptions(schema: dict) -> dict[str, str]:
    """'Definition.field' (or 'Definition') -> description, over the whole schema."""
    out = {}
    for name, definition in {"": schema, **schema.get("$defs", {})}.items():
        if "description" in definition:
            out[name] = definition["description"]
        for field, prop in definition.get("properties", {}).items():
            if "description" in prop:
                out[f"{name}.{field}"] = prop["description"]
    return out


def test_schema_descriptions_state_the_tolerance_conventions():
    found = _descriptions(CampaignSpec.model_json_schema())
    assert "sigma per axis" in found["Rayleigh.scale"] and "T/3.44" in found["Rayleigh.scale"]
    assert "3.44" in found["Rayleigh"]
    assert "x/3" in found["Normal.std"] and "3 sigma" in found["Normal"]
    assert "ln(1 + x/100)/3" in found["LogNormal.sigma"] and "positive" in found["LogNormal"]
    assert "inspection" in found["TruncNormal"]
    assert "T/3.44" in found[".tolerances"] and "x/3" in found[".tolerances"]


@pytest.mark.parametrize("model", [CampaignSpec, VehicleConfig])
def test_schema_descriptions_cite_only_files_in_the_repository(model):
    text = json.dumps(model.model_json_schema())
    assert "shared/" not in text and not re.search(r"(?<!docs/)physics\.md", text)
    cited = set(re.findall(r"(?:docs|configs)/[\w.-]+\.(?:md|yaml)", text))
    assert cited  # the conventions are cited, and each file exists
    for path in cited:
        assert (REPO / path).is_file(), path


def test_the_fixed_scale_of_3_44_is_the_rayleigh_quantile():
    """The 3.44 of the descriptions: F(T) = 1 - exp(-T^2 / (2 sigma^2)) = 0.9973 at T = 3.44 sigma."""
    from scipy import stats

    assert stats.rayleigh.ppf(0.9973) == pytest.approx(3.44, abs=0.005)
    assert 2 * stats.norm.cdf(3.0) - 1 == pytest.approx(0.9973, abs=1e-4)  # the 3-sigma share

