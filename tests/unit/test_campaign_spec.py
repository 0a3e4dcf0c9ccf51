"""Campaign spec: the shipped file, `--set` overrides, `set` on the vehicle, and every bad input
rejected with the field's path in the message."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError
from scipy import stats

from tolerance.models.campaigns import check_against_vehicle, load_campaign
from tolerance.specs.campaign import SEED_BLOCK, CampaignSpec, Polar
from tolerance.specs.support import LOG_CROSSING, SupportWarning
from tolerance.specs.loading import SpecError
from tolerance.specs.vehicle import VehicleConfig

ROOT = Path(__file__).resolve().parents[2]
BASELINE = ROOT / "configs" / "baseline-tolerances.yaml"
REFERENCE = ROOT / "configs" / "reference-1969.yaml"


def minimal(**changes) -> dict:
    data = {
        "vehicle": "unused.yaml",
        "samples": 1000,
        "seed": 1,
        "tolerances": {
            "asymmetry.cn0": {"dist": "normal", "mean": 0.0, "std": 1e-4},
            "asymmetry.cm0": {"dist": "uniform", "low": -1e-4, "high": 1e-4},
        },
        "models": {"screen": "analytical"},  # the fastest screen, stated (the default is linear)
    }
    return data | changes


def test_shipped_campaign_loads_with_its_vehicle():
    campaign, vehicle = load_campaign(BASELINE)
    assert campaign.name == "baseline-tolerances"
    assert (campaign.samples, campaign.seed, campaign.design) == (100000, 20261212, "random")
    assert campaign.chunk_size % SEED_BLOCK == 0
    assert isinstance(campaign.tolerances["asymmetry.cg_offset"], Polar)
    assert campaign.tolerances["asymmetry.cg_offset"].angle.high == pytest.approx(2 * np.pi)
    assert campaign.perturbed_fields == (
        "asymmetry.cn0", "asymmetry.cm0", "asymmetry.cg_offset_y_ft", "asymmetry.cg_offset_z_ft", "entry.roll_rate_rad_s",
    )  # fmt: skip
    assert [t.name for t in campaign.tables] == ["asymmetry.cn0", "asymmetry.cn0 x asymmetry.cm0"]
    assert campaign.limits == {"max_load_factor_g": 10.0}
    assert (campaign.gate.max_lockin_probability, campaign.gate.confidence) == (1e-3, 0.95)
    assert (campaign.models.screen, campaign.models.truth, campaign.models.truth_samples) == ("linear", "sixdof", 1000)
    assert vehicle.name == "reference-1969" and vehicle.entry.roll_rate_rad_s == 12.56


def test_overrides_reach_dotted_tolerance_keys_and_set():
    campaign, vehicle = load_campaign(
        BASELINE,
        ["samples=1000", "tolerances.asymmetry.cn0.std=0.0002", "tolerances.asymmetry.cg_offset.radius.scale=0.002",
         "set.entry.roll_rate_rad_s=13.5", "tables.0.bins=5", "design=lhs"],
    )  # fmt: skip
    assert campaign.samples == 1000 and campaign.design == "lhs"
    assert campaign.tolerances["asymmetry.cn0"].std == 0.0002
    assert campaign.tolerances["asymmetry.cg_offset"].radius.scale == 0.002
    assert campaign.tables[0].bins == 5
    assert vehicle.entry.roll_rate_rad_s == 13.5


def test_override_adds_and_replaces_whole_rules():
    campaign, _ = load_campaign(
        BASELINE,
        ["tolerances.mass.mass_slug={dist: lognormal, median: 2.7, sigma: 0.01}", "tolerances.asymmetry.cm0={dist: fixed, value: 1.0e-4}"],
    )
    assert campaign.tolerances["mass.mass_slug"].sigma == 0.01
    assert campaign.tolerances["asymmetry.cm0"].dist == "fixed"
    assert "mass.mass_slug" in campaign.perturbed_fields


def test_override_of_a_field_of_a_missing_rule_is_an_error():
    with pytest.raises(SpecError, match="tolerances.mass.mass_slug.std.*no tolerance"):
        load_campaign(BASELINE, ["tolerances.mass.mass_slug.std=1"])


def test_vehicle_path_is_relative_to_the_campaign_file(tmp_path, monkeypatch):
    vehicle = yaml.safe_load(REFERENCE.read_text())
    vehicle["name"] = "moved"
    (tmp_path / "vehicles").mkdir()
    (tmp_path / "vehicles" / "v.yaml").write_text(yaml.safe_dump(vehicle))
    campaign = yaml.safe_load(BASELINE.read_text()) | {"vehicle": "../vehicles/v.yaml"}
    (tmp_path / "campaigns").mkdir()
    (tmp_path / "campaigns" / "c.yaml").write_text(yaml.safe_dump(campaign))
    monkeypatch.chdir(ROOT / "configs")
    _, loaded = load_campaign(tmp_path / "campaigns" / "c.yaml")
    assert loaded.name == "moved"


def test_external_folder_is_relative_to_the_campaign_file(tmp_path, monkeypatch):
    """models.external.folder (default: the campaign's own folder) is made absolute from the
    campaign file's folder, whatever the working directory, and stays absolute when given so."""
    campaign = yaml.safe_load(BASELINE.read_text()) | {"vehicle": str(REFERENCE)}
    campaign["models"] = {"screen": "analytical", "truth": "external", "external": {"command": ["./sim"]}}
    (tmp_path / "campaigns").mkdir()
    path = tmp_path / "campaigns" / "c.yaml"
    path.write_text(yaml.safe_dump(campaign))
    monkeypatch.chdir(ROOT / "configs")
    assert load_campaign(path)[0].models.external.folder == str(tmp_path / "campaigns")
    assert load_campaign(path, ["models.external.folder=../sims"])[0].models.external.folder == str(tmp_path / "sims")
    assert load_campaign(path, ["models.external.folder=/opt/sim"])[0].models.external.folder == "/opt/sim"


def test_set_reaches_default_fields_and_list_items():
    _, vehicle = load_campaign(
        BASELINE, ["set.numerics.roll_step_s=0.02", "set.aero.table.0.ca=0.13", "set.asymmetry.cg_offset_z_ft=0.001"]
    )
    assert vehicle.numerics.roll_step_s == 0.02
    assert vehicle.aero.table[0].ca == 0.13
    assert vehicle.asymmetry.cg_offset_z_ft == 0.001
    assert vehicle.entry.roll_rate_rad_s == 12.56  # the campaign's own `set` is kept


def test_set_is_validated_by_the_vehicle_spec():
    with pytest.raises(SpecError, match=r"campaign's `set`: `mass.mass_slug`: Input should be greater than 0"):
        load_campaign(BASELINE, ["set.mass.mass_slug=-1.0"])


BAD = [
    ("tolerances.asymmetry.cn0.dist=gauss", ["`tolerances.asymmetry.cn0.dist`", "gauss"]),
    ("tolerances.asymmetry.cn0.std=-1", ["`tolerances.asymmetry.cn0.std`", "greater than 0"]),
    ("tolerances.asymmetry.cn0.std=0", ["`tolerances.asymmetry.cn0.std`", "greater than 0"]),
    ("tolerances.asymmetry.cn0.sd=1", ["`tolerances.asymmetry.cn0.sd` is not a known field"]),
    ("tolerances.asymmetry.cn0={dist: normal, mean: 0}", ["`tolerances.asymmetry.cn0.std` is required"]),
    ("tolerances.entry.roll_rate_rad_s.low=18", ["`tolerances.entry.roll_rate_rad_s`", "low must be below high"]),
    ("tolerances.entry.roll_rate_rad_s.low=40", ["`tolerances.entry.roll_rate_rad_s`", "low must be below high"]),
    ("tolerances.entry.roll_rate_rad_s={dist: truncnormal, mean: 0, std: 1, low: 40, high: 50}",
     ["`tolerances.entry.roll_rate_rad_s`", "no probability"]),
    ("tolerances.asymmetry.cm0={dist: uniform, low: 1, high: 1}", ["`tolerances.asymmetry.cm0`", "low must be below high"]),
    ("tolerances.asymmetry.cm0={dist: lognormal, median: 1, sigma: -0.1}", ["`tolerances.asymmetry.cm0.sigma`"]),
    ("tolerances.asymmetry.cm0={dist: lognormal, median: 0, sigma: 0.1}", ["`tolerances.asymmetry.cm0.median`"]),
    ("tolerances.asymmetry.cm0={dist: rayleigh, scale: -1}", ["`tolerances.asymmetry.cm0.scale`"]),
    ("tolerances.asymmetry.cm0={dist: fixed, value: .nan}", ["`tolerances.asymmetry.cm0.value`"]),
    ("tolerances.asymmetry.cg_offset.radius={dist: normal, mean: 0, std: 1}",
     ["`tolerances.asymmetry.cg_offset.radius`", "must not be negative"]),
    ("tolerances.asymmetry.cg_offset.angle={dist: gamma}", ["`tolerances.asymmetry.cg_offset.angle.dist`", "gamma"]),
    ("tolerances={}", ["`tolerances`", "at least 1"]),
    ("samples=0", ["`samples`", "greater than 0"]),
    ("samples=-5", ["`samples`", "greater than 0"]),
    ("samples=many", ["`samples`"]),
    ("seed=-1", ["`seed`"]),
    ("design=halton", ["`design`"]),
    ("design=sobol", ["`design`", "2**30"]),  # with samples = 2**31 below
    ("chunk_size=20000", ["`chunk_size`", "multiple of the seed block 4096"]),
    ("chunk_size=0", ["`chunk_size`"]),
    ("sample=10", ["`sample` is not a known field"]),
    ("tolerances.asymmetry.cnx={dist: fixed, value: 0}", ["`tolerances.asymmetry.cnx`", "not a numeric field", "asymmetry.cn0"]),
    ("tolerances.asymmetry.offset={dist: polar, radius: {dist: rayleigh, scale: 1}}",
     ["`tolerances.asymmetry.offset`", "`asymmetry.offset_y_ft` is not a numeric field"]),
    ("tolerances.name={dist: fixed, value: 1}", ["`tolerances.name`", "not a numeric field"]),
    ("tolerances.aero.table.0.mach={dist: fixed, value: 1}", ["`tolerances.aero.table.0.mach`", "Mach"]),
    ("tolerances.asymmetry.cg_offset_y_ft={dist: fixed, value: 0}", ["`tolerances`", "perturbed by both"]),
    ("set.entry.roll_rate=1", ["`set.entry.roll_rate`", "not a numeric field", "entry.roll_rate_rad_s"]),
    ("set.entry.roll_rate_rad_s=fast", ["`set.entry.roll_rate_rad_s`"]),
    ("tables.0.by=entry.velocity_ft_s", ["`tables`", "`entry.velocity_ft_s` is not sampled"]),
    ("tables.0.bins=0", ["`tables.0.bins`", "greater than 0"]),
    ("tables.0.by=[asymmetry.cn0, asymmetry.cm0, entry.roll_rate_rad_s]", ["`tables.0.by`", "one or two"]),
    ("tables.0.by=[asymmetry.cn0, asymmetry.cn0]", ["`tables.0.by`", "distinct"]),
    ("correlation={paths: [asymmetry.cn0, asymmetry.cm0], matrix: [[1, 0.5], [0.4, 1]]}", ["`correlation`", "symmetric"]),
    ("correlation={paths: [asymmetry.cn0, asymmetry.cm0], matrix: [[1, 0.5], [0.5, 2]]}", ["`correlation`", "unit diagonal"]),
    ("correlation={paths: [asymmetry.cn0, asymmetry.cm0], matrix: [[1, 1], [1, 1]]}", ["`correlation`", "positive definite"]),
    ("correlation={paths: [asymmetry.cn0, asymmetry.cm0], matrix: [[1, 0.5]]}", ["`correlation`", "2 x 2"]),
    ("correlation={paths: [asymmetry.cn0, asymmetry.cm0], matrix: [[1, 1.5], [1.5, 1]]}", ["`correlation`", "[-1, 1]"]),
    ("correlation={paths: [asymmetry.cn0, mass.mass_slug], matrix: [[1, 0], [0, 1]]}",
     ["`correlation`", "`mass.mass_slug` is not a tolerance key"]),
    ("correlation={paths: [asymmetry.cn0, asymmetry.cg_offset], matrix: [[1, 0], [0, 1]]}", ["`correlation`", "polar"]),
    ("correlation={paths: [asymmetry.cn0], matrix: [[1]]}", ["`correlation.paths`"]),
    ("models.truth_samples=-1", ["`models.truth_samples`"]),
    ("models.truth_samples=200000", ["`models`", "truth_samples (200000) cannot exceed", "(100000)"]),
    ("models.truth=nosuch", ["`models.truth`", "unknown model 'nosuch'", "choose one of", "sixdof"]),
    ("models.screen=analytic", ["`models.screen`", "did you mean `analytical`"]),
    ("models.truth=linear", ["`models`", "truth is the screen model", "truth: null"]),
    ("models.cost=3", ["`models.cost` is not a known field"]),
    ("sixdof={samples: 200}", ["`sixdof` section is now `models:"]),
    ("models.truth=external", ["`models`", "truth is `external`", "describe it in `models.external`"]),
    ("models={screen: external, truth: sixdof}", ["`models`", "screen is `external`", "`models.external`"]),
    ("models.external={returns: histories}", ["`models.external.command`"]),
    ("models.external={command: [x], jobs: 0}", ["`models.external.jobs`"]),
    ("gate.max_lockin_probability=0", ["`gate.max_lockin_probability`"]),
    ("gate.confidence=1.5", ["`gate.confidence`"]),
    ("limits.lockin=1", ["`limits`", "lockin"]),
    ("limits.max_load_factor_g=.inf", ["`limits.max_load_factor_g`"]),
    ("vehicle=nope.yaml", ["cannot read config", "nope.yaml"]),
]


@pytest.mark.parametrize(("override", "expected"), BAD, ids=[b[0] for b in BAD])
def test_bad_input_names_the_field(override, expected):
    extra = ["samples=2147483648"] if override == "design=sobol" else []
    with pytest.raises(SpecError) as info:
        load_campaign(BASELINE, [*extra, override])
    message = without_union_tags(str(info.value))
    for text in expected:
        assert text in message


def without_union_tags(message: str) -> str:
    """`tolerances.x.normal.std` -> `tolerances.x.std`: describe_errors keeps pydantic's
    union tag in the path today (see test_specs.py); the test accepts either form."""
    return re.sub(r"\.(fixed|normal|truncnormal|uniform|lognormal|rayleigh|polar)(?=[.`])", "", message)


def test_validation_error_locates_the_field():
    data = minimal()
    data["tolerances"]["asymmetry.cn0"]["std"] = -1.0
    with pytest.raises(ValidationError) as info:
        CampaignSpec.model_validate(data)
    assert [e["loc"] for e in info.value.errors()] == [("tolerances", "asymmetry.cn0", "normal", "std")]


def test_defaults():
    data = minimal()
    del data["models"]
    campaign = CampaignSpec.model_validate(data)
    assert campaign.design == "random" and campaign.chunk_size % SEED_BLOCK == 0
    assert campaign.set == {} and campaign.limits == {} and campaign.tables == [] and campaign.correlation is None
    assert (campaign.models.screen, campaign.models.truth, campaign.models.truth_model) == ("linear", None, None)
    assert 0 < campaign.gate.confidence < 1
    assert campaign.sampled_columns == ("sample_id", "asymmetry.cn0", "asymmetry.cm0")


def test_check_against_vehicle():
    vehicle = VehicleConfig.model_validate(yaml.safe_load(REFERENCE.read_text()))
    tolerances = minimal()["tolerances"] | {"mass.mass_slug": {"dist": "lognormal", "median": 2.7, "sigma": 0.01}}
    check_against_vehicle(CampaignSpec.model_validate(minimal(tolerances=tolerances)), vehicle)
    with pytest.raises(SpecError, match=r"`tolerances.mass.mass`: `mass.mass` is not a numeric field"):
        check_against_vehicle(CampaignSpec.model_validate(minimal(tolerances={"mass.mass": {"dist": "fixed", "value": 1}})), vehicle)


def test_table_paths_resolve_to_sampled_columns():
    tolerances = minimal()["tolerances"] | {"asymmetry.cg_offset": {"dist": "polar", "radius": {"dist": "rayleigh", "scale": 1e-3}}}
    campaign = CampaignSpec.model_validate(
        minimal(tolerances=tolerances, tables=[{"by": "asymmetry.cg_offset"}, {"by": ["asymmetry.cg_offset.angle_rad", "asymmetry.cn0"]}])
    )
    assert campaign.column_of("asymmetry.cg_offset") == "asymmetry.cg_offset.radius"
    assert campaign.column_of("asymmetry.cn0") == "asymmetry.cn0"
    assert campaign.tables[1].name == "asymmetry.cg_offset.angle_rad x asymmetry.cn0"


finite = st.floats(-1e6, 1e6, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(low=finite, high=finite)
def test_uniform_is_valid_exactly_when_low_below_high(low, high):
    data = minimal(tolerances={"asymmetry.cn0": {"dist": "uniform", "low": low, "high": high}})
    if low < high:
        assert CampaignSpec.model_validate(data).tolerances["asymmetry.cn0"].high == high
    else:
        with pytest.raises(ValidationError, match="low must be below high"):
            CampaignSpec.model_validate(data)


@settings(max_examples=40, deadline=None)
@given(k=st.integers(2, 5), rank_deficit=st.integers(0, 2), seed=st.integers(0, 2**32 - 1))
def test_correlation_accepted_exactly_when_full_rank(k, rank_deficit, seed):
    rank = max(1, k - rank_deficit)
    a = np.random.default_rng(seed).normal(size=(k, rank))
    cov = a @ a.T + (1e-3 * np.eye(k) if rank == k else 0)
    d = np.sqrt(np.diag(cov))
    r = cov / np.outer(d, d)
    r = (r + r.T) / 2
    np.fill_diagonal(r, 1.0)
    paths = [f"asymmetry.c{i}" for i in range(k)]
    data = minimal(
        tolerances={p: {"dist": "normal", "mean": 0, "std": 1} for p in paths},
        correlation={"paths": paths, "matrix": r.tolist()},
    )
    if rank == k:
        assert np.allclose(CampaignSpec.model_validate(data).correlation.cholesky @ CampaignSpec.model_validate(data).correlation.cholesky.T, r)
    else:
        with pytest.raises(ValidationError, match="positive definite"):
            CampaignSpec.model_validate(data)


@pytest.mark.parametrize(
    "rule, field, named",
    [
        ("{dist: normal, mean: 2.7, std: 0.5}", "mass.mass_slug", "mass.mass_slug"),  # negative 5.4 sigma away
        ("{dist: uniform, low: -0.01, high: 0.01}", "aero.table.0.cma_per_rad", "aero.table.0.cma_per_rad"),
        ("{dist: uniform, low: 0.3, high: 2.8}", "mass.roll_inertia_slug_ft2", "mass.pitch_inertia_slug_ft2"),
    ],
)
def test_tolerance_support_must_satisfy_the_field(rule, field, named):
    with pytest.raises(SpecError, match=named):
        load_campaign(BASELINE, [f"tolerances.{field}={rule}"])


@pytest.mark.parametrize(
    "rules, named, probability",
    [
        # a normal on a positive field, its crossing 9 sigma away: exactly Phi(-9)
        ({"mass.mass_slug": "{dist: normal, mean: 2.7, std: 0.3}"}, "mass.mass_slug", stats.norm.logsf(9.0)),
        # lognormal inertias, I / I_x = 8.55 with 12.9 % sigmas: P(I_x >= I) = Phi(-ln(8.55) / (0.129 sqrt(2))),
        # which the check's bound exceeds (it holds for any correlation)
        ({"mass.pitch_inertia_slug_ft2": "{dist: lognormal, median: 2.705263, sigma: 0.129}",
          "mass.roll_inertia_slug_ft2": "{dist: lognormal, median: 0.3163414, sigma: 0.129}"},
         "mass.pitch_inertia_slug_ft2", stats.norm.logsf(np.log(2.705263 / 0.3163414) / (0.129 * np.sqrt(2)))),
    ],
)  # fmt: skip
def test_tolerance_crossing_only_beyond_8_sigma_is_accepted_with_its_probability(rules, named, probability):
    with pytest.warns(SupportWarning, match=named) as record:
        campaign, _ = load_campaign(BASELINE, [f"tolerances.{k}={v}" for k, v in rules.items()])
    assert set(rules) <= set(campaign.perturbed_fields)
    mantissa, exponent = re.search(r": (?:at most )?([0-9.]+)e(-?[0-9]+)", str(record[0].message)).groups()
    log_stated = np.log(float(mantissa)) + int(exponent) * np.log(10.0)
    assert probability - 0.1 <= log_stated <= LOG_CROSSING  # the truth or a bound above it, below 8 sigma's


@pytest.mark.parametrize(
    "rules",
    [
        {"mass.mass_slug": "{dist: normal, mean: 2.7, std: 0.01}"},  # 270 sigma: Phi(-270) = 1e-15800
        {"mass.pitch_inertia_slug_ft2": "{dist: lognormal, median: 2.705263, sigma: 0.02}",  # a 2 % measurement
         "mass.roll_inertia_slug_ft2": "{dist: lognormal, median: 0.3163414, sigma: 0.02}"},  # fmt: skip
    ],
)
def test_tolerance_crossing_below_1e_20_is_accepted_unmentioned(rules):
    with warnings.catch_warnings():
        warnings.simplefilter("error", SupportWarning)
        campaign, _ = load_campaign(BASELINE, [f"tolerances.{k}={v}" for k, v in rules.items()])
    assert set(rules) <= set(campaign.perturbed_fields)


def test_tolerance_crossing_within_8_sigma_is_refused_with_its_probability():
    rules = ["tolerances.mass.pitch_inertia_slug_ft2={dist: lognormal, median: 2.705263, sigma: 0.4}",
             "tolerances.mass.roll_inertia_slug_ft2={dist: lognormal, median: 0.3163414, sigma: 0.4}"]  # fmt: skip
    with pytest.raises(SpecError, match=r"mass.pitch_inertia_slug_ft2.*probability at most [0-9.]+e-"):
        load_campaign(BASELINE, rules)


def test_tolerance_inside_the_field_range_is_accepted():
    campaign, _ = load_campaign(BASELINE, ["tolerances.aero.table.0.cma_per_rad={dist: uniform, low: -0.03, high: -0.01}"])
    assert "aero.table.0.cma_per_rad" in campaign.perturbed_fields


def test_a_batch_refuses_a_draw_outside_its_field_naming_the_sample():
    """What the 8-sigma rule lets through is refused when drawn: the sample named."""
    from tolerance.models.batch import make_batch

    vehicle = load_campaign(BASELINE)[1]
    with pytest.raises(SpecError, match=r"sample 8: the roll inertia 3.0 reaches `mass.pitch_inertia_slug_ft2`"):
        make_batch(vehicle, {"mass.roll_inertia_slug_ft2": [0.3, 3.0]}, ids=np.array([7, 8]))
    with pytest.raises(SpecError, match=r"vehicle 1 of the batch: `mass.mass_slug` = -1.0 is outside its range"):
        make_batch(vehicle, {"mass.mass_slug": [2.7, -1.0]})
    assert make_batch(vehicle, {"mass.mass_slug": [2.7, 2.8]}).n == 2


@pytest.mark.parametrize(("overrides", "truth_model"), [
    (["models.truth=null"], None),
    (["models.truth="], None),
    (["models.truth_samples=0"], None),
    (["models.screen=sixdof", "models.truth=null"], None),
    (["models.truth_samples=10"], "sixdof"),
    (["models.truth=jsbsim"], "jsbsim"),
    (["models.truth=external", "models.external={command: [./sim]}"], "external"),
])  # fmt: skip
def test_models_overrides(overrides, truth_model):
    campaign, _ = load_campaign(BASELINE, overrides)
    assert campaign.models.truth_model == truth_model
