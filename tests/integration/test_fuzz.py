"""Fuzzing the input boundary: campaign files generated from the campaign's JSON Schema
(`tolerance schema campaign`, by hypothesis-jsonschema) and mutations of the shipped configs
(a field deleted, retyped or set to an extreme, NaN, huge numbers), run through
`tolerance.cli.main` in-process. Whatever the input: exit 0, 1 or 2, never an exception or an
internal error, and nothing half-written in the run directory.

Bounded for CI (30 campaigns from the schema, 90 mutations); TOLERANCE_FUZZ_EXAMPLES=N draws N
and 3 N for a larger corpus.
Runs are kept small (64 samples, at most 2 truth runs); a mutated vehicle is simulated only
when its run is short (a valid but long run is no fault: the memory limit is tested elsewhere).
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import pyarrow.feather as feather
import pyarrow.parquet as pq
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tolerance.campaign import store
from tolerance.cli import main
from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.fields import per_vehicle_fields
from tolerance.specs.vehicle import VehicleConfig

from ..conftest import CONFIGS, REFERENCE

hypothesis_jsonschema = pytest.importorskip("hypothesis_jsonschema")

FUZZ_EXAMPLES = int(os.environ.get("TOLERANCE_FUZZ_EXAMPLES", "30"))
# Drawing from the schema is the slow part (~0.4 s a campaign); mutations are cheap: three times as many.
FUZZ = settings(max_examples=FUZZ_EXAMPLES, deadline=None, database=None, suppress_health_check=list(HealthCheck))
FUZZ_MUTATIONS = settings(FUZZ, max_examples=3 * FUZZ_EXAMPLES)
SAMPLES = 64
SHORT_RUN_STEPS = 20_000  # roll steps of a mutated vehicle that is also simulated
REFERENCE_VEHICLE = VehicleConfig.model_validate(yaml.safe_load(REFERENCE.read_text()))
SCALAR_FIELDS = [f for f in per_vehicle_fields(REFERENCE_VEHICLE) if not f.startswith("asymmetry.cg_offset")]
POLAR_KEY = "asymmetry.cg_offset"


def _generation_schema(schema: dict) -> dict:
    """The campaign's schema as hypothesis-jsonschema reads it fastest: references inlined,
    2020-12 `prefixItems` as draft-7 `items` lists, and pydantic's discriminated `oneOf` as
    `anyOf` (the branches' `dist` constants exclude each other, so the set is the same)."""
    defs = schema.get("$defs", {})

    def walk(node):
        if isinstance(node, dict):
            if "$ref" in node:
                return walk(defs[node["$ref"].rsplit("/", 1)[1]])
            renamed = {"prefixItems": "items", "oneOf": "anyOf"}
            return {renamed.get(k, k): walk(v) for k, v in node.items() if k not in ("$defs", "discriminator")}
        if isinstance(node, list):
            return [walk(v) for v in node]
        return node

    return walk(schema)


def _schema_from_cli() -> dict:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["schema", "campaign", "--json"]) == 0
    schema = json.loads(out.getvalue())
    schema.pop("$schema", None)  # the dialect line the CLI adds
    assert schema == json.loads(json.dumps(CampaignSpec.model_json_schema()))
    return schema


SCHEMA = _generation_schema(_schema_from_cli())
PROPERTIES = {k: hypothesis_jsonschema.from_schema(v) for k, v in SCHEMA["properties"].items()}


@st.composite
def generated_campaigns(draw) -> dict:
    """A campaign drawn from the schema, then (each with some chance) repaired towards a valid
    run, so that the fuzz reaches past the first refusal: the shipped vehicle, whole seed
    blocks, registered models, tolerance keys that are real fields."""
    required = set(SCHEMA["required"])
    data = draw(st.fixed_dictionaries({k: v for k, v in PROPERTIES.items() if k in required},
                                      optional={k: v for k, v in PROPERTIES.items() if k not in required}))  # fmt: skip
    if draw(st.integers(0, 9)):
        data["vehicle"] = str(REFERENCE)
    if draw(st.booleans()):
        data["chunk_size"] = 4096
    if draw(st.booleans()):
        data["models"] = {"screen": draw(st.sampled_from(["analytical", "sixdof"])), "truth": None}
    if draw(st.integers(0, 3)):
        tolerances = {}
        for dist in data["tolerances"].values():
            key = POLAR_KEY if dist.get("dist") == "polar" else draw(st.sampled_from(SCALAR_FIELDS))
            tolerances[key] = dist
        data["tolerances"] = tolerances or data["tolerances"]
    for key in ("set", "limits", "tables", "correlation"):
        if key in data and draw(st.booleans()):
            del data[key]
    return data


SHIPPED = {name: yaml.safe_load((CONFIGS / name).read_text()) for name in sorted(os.listdir(CONFIGS))}
EXTREMES = [None, True, "text", [], {}, [1, 2], {"x": 1}, 0, -1, 1, 2**63, -(2**63), 10**30, 1e308, -1e308, 5e-324,
            1e-300, math.nan, math.inf, -math.inf, 0.5, "1e3", "nan"]  # fmt: skip


def _leaves(node, prefix=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _leaves(v, prefix + (i,))
    yield prefix


@st.composite
def mutated_configs(draw) -> tuple[str, dict]:
    """(shipped config name, the config with one to three fields deleted, retyped or extreme)."""
    name = draw(st.sampled_from(sorted(SHIPPED)))
    data = json.loads(json.dumps(SHIPPED[name]))
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _leaves(data) if p]
        if not paths:
            break
        *parents, last = draw(st.sampled_from(paths))
        node = data
        for key in parents:
            node = node[key]
        if draw(st.integers(0, 4)) == 0:
            node.pop(last)
        else:
            node[last] = copy.deepcopy(draw(st.sampled_from(EXTREMES)))
    return name, data


def _write(folder: Path, data: dict, name: str = "fuzz.yaml") -> Path:
    path = folder / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))  # ASCII: odd strings become YAML escapes
    return path


def _call(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main([str(a) for a in argv])
    return code, err.getvalue()


def _assert_clean(code: int, err: str) -> None:
    assert code in (0, 1, 2), (code, err)
    assert "Traceback" not in err and "internal error" not in err, err
    if code == 2:  # one paragraph, after the one-line warnings a campaign may have earned before it was refused
        lines = err.rstrip("\n").split("\n")  # not splitlines(): a fuzzed key may hold \x1e and the like
        assert all(": warning: " in line for line in lines[:-1]) and len(lines) == len(set(lines)), err
        assert lines[-1].startswith("tolerance ") and ": error: " in lines[-1], err


def _assert_not_half_written(out: Path) -> None:
    """No temporary file left, every file readable, every checkpoint with its record."""
    if not out.exists():
        return
    assert not [p for p in out.rglob("*") if store.is_temporary(p)]
    for path in out.rglob("*.parquet"):
        pq.read_metadata(path)
    if (out / store.MANIFEST).exists():
        store.read_manifest(out)
    for chunk in (out / "chunks").glob("*.arrow") if (out / "chunks").is_dir() else ():
        feather.read_table(chunk)
        assert store.record_path(chunk).exists(), chunk


def _run_campaign(data: dict) -> None:
    folder = Path(tempfile.mkdtemp(prefix="fuzz-"))
    try:
        models = data.get("models")
        if isinstance(models, dict) and isinstance(models.get("truth_samples"), int) and models["truth_samples"] > 2:
            models["truth_samples"] = 2
        out = folder / "run"
        code, err = _call(["run", _write(folder, data), "--out", out, "--samples", SAMPLES])
        _assert_clean(code, err)
        _assert_not_half_written(out)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


@FUZZ
@given(generated_campaigns())
def test_campaigns_from_the_schema(data):
    _run_campaign(data)


@FUZZ_MUTATIONS
@given(mutated_configs())
def test_mutated_shipped_configs(case):
    name, data = case
    if "vehicle" in data or "tolerances" in data:  # a campaign: its vehicle beside it
        if isinstance(data.get("vehicle"), str):
            data["vehicle"] = str(CONFIGS / data["vehicle"])
        _run_campaign(data)
        return
    folder = Path(tempfile.mkdtemp(prefix="fuzz-"))
    try:
        path = _write(folder, data)
        code, err = _call(["validate", path])
        _assert_clean(code, err)
        if code == 0 and _short(VehicleConfig.model_validate(yaml.safe_load(path.read_text()))):
            for model in ("analytical", "sixdof"):
                code, err = _call(["simulate", path, "--model", model, "--out", folder / f"{model}.parquet"])
                _assert_clean(code, err)
                assert code == 0 or not (folder / f"{model}.parquet").exists()
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _short(vehicle: VehicleConfig) -> bool:
    numerics = vehicle.numerics
    return (numerics.max_time_s / numerics.roll_step_s < SHORT_RUN_STEPS
            and numerics.max_time_s / numerics.sixdof_step_s < 50 * SHORT_RUN_STEPS and vehicle.entry.altitude_ft < 1e7)  # fmt: skip
