"""Bad input of every kind the reliability review found: refused before any work with exit 2
and one paragraph naming the field, nothing written."""

import json
import shutil

import pytest
import yaml

from tolerance.campaign import store
from tolerance.cli import main
from tolerance.models.campaigns import load_campaign
from tolerance.specs.campaign import SEED_BLOCK
from tolerance.specs.fields import per_vehicle_fields
from tolerance.specs.limits import GIB, available_memory_bytes, memory_estimate
from tolerance.specs.loading import SpecError

from ..conftest import CONFIGS, REFERENCE
from .test_campaign import BASE, run, write_campaign


def refused(capsys, argv, *names):
    """main(argv) exits 2 with one paragraph on stderr naming `names`, and no traceback."""
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1, err
    for name in names:
        assert name in err, (name, err)
    return err


@pytest.mark.parametrize(
    "changes, names",
    [
        ({"set": {"numerics.roll_step_s": 1e-7}}, ["GiB", "numerics.roll_step_s", "available"]),
        ({"samples": 10**12}, ["GiB", "1,000,000,000,000", "fewer samples"]),
        ({"tables": [{"by": "asymmetry.cn0", "bins": 10**9}]}, ["tables", "0.bins", "empty"]),
        ({"samples": 10**6, "tables": [{"by": ["asymmetry.cn0", "asymmetry.cm0"], "bins": 10**5}]}, ["GiB", "table bins"]),
        ({"tables": [{"by": [["asymmetry.cn0", "asymmetry.cm0"]]}]}, ["tables", "by", "one or two paths"]),
        ({"tables": [], "tolerances": {"numerics.roll_step_s": {"dist": "uniform", "low": 0.05, "high": 0.1}}}, ["numerics.roll_step_s", "per-vehicle"]),
        ({"tables": [], "tolerances": {"classifier.lock_floor": {"dist": "uniform", "low": 0.8, "high": 0.9}}}, ["classifier.lock_floor", "per-vehicle"]),
        ({"tables": [], "tolerances": {"earth.gravity_ft_s2": {"dist": "normal", "mean": 32.174, "std": 0.01}}}, ["earth.gravity_ft_s2", "per-vehicle"]),
        ({"tables": [], "tolerances": {"aero.table.0.mach": {"dist": "uniform", "low": 0.0, "high": 1.0}}}, ["aero.table.0.mach", "Mach"]),
    ],
    ids=["roll-step-1e-7", "1e12-samples", "1e9-bins", "1e10-cells", "nested-by", "numerics", "classifier", "earth", "mach-node"],
)  # fmt: skip
def test_refused_at_validation(capsys, tmp_path, changes, names):
    path = write_campaign(tmp_path, **changes)
    refused(capsys, ["run", path, "--out", tmp_path / "never"], *names)
    assert not (tmp_path / "never").exists()


def test_duplicate_yaml_keys_are_refused(capsys, tmp_path):
    path = tmp_path / "twice.yaml"
    path.write_text(yaml.safe_dump(BASE, sort_keys=False) + "seed: 8\n")
    refused(capsys, ["run", path, "--out", tmp_path / "never"], "seed", "twice", "line")
    vehicle = tmp_path / "vehicle.yaml"
    vehicle.write_text(REFERENCE.read_text().replace("  cn0: 0.000260", "  cn0: 0.000260\n  cn0: 0.0003"))
    refused(capsys, ["validate", vehicle], "cn0", "twice", "line")
    refused(capsys, ["validate", REFERENCE, "--set", "asymmetry={cn0: 1.0e-4, cn0: 2.0e-4}"], "cn0", "twice")


def test_simulate_of_a_vehicle_whose_outcome_is_not_finite(capsys):
    refused(capsys, ["simulate", REFERENCE, "--set", "mass.mass_slug=1e-9"], "not finite", "nan")


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("finished")
    path = write_campaign(tmp, samples=SEED_BLOCK)
    run(path, tmp / "run")
    return path, tmp / "run"


@pytest.mark.parametrize(
    "damage, names",
    [
        (lambda d: _edit_manifest(d, config_hash=12345), ["config_hash", "int"]),
        (lambda d: _edit_manifest(d, versions="1.0"), ["versions", "str"]),
        (lambda d: (d / "chunks").write_text("not a folder"), ["chunks", "not a directory"]),
    ],
    ids=["integer-config-hash", "versions-string", "chunks-a-file"],
)
def test_damaged_run_directory_is_refused_on_resume(capsys, finished, tmp_path, damage, names):
    path, done = finished
    copy = tmp_path / "run"
    shutil.copytree(done, copy)
    damage(copy)
    before = {p.name: p.stat().st_mtime_ns for p in copy.iterdir()}
    refused(capsys, ["run", path, "--out", copy, "--resume"], *names)
    assert {p.name: p.stat().st_mtime_ns for p in copy.iterdir()} == before


def _edit_manifest(run_dir, **changes):
    manifest = json.loads((run_dir / store.MANIFEST).read_text())
    (run_dir / store.MANIFEST).write_text(json.dumps({**manifest, **changes}))


def test_per_vehicle_fields_are_what_the_batch_reads(reference):
    fields = per_vehicle_fields(reference)
    assert "mass.mass_slug" in fields and "aero.table.0.cma_per_rad" in fields and "entry.roll_rate_rad_s" in fields
    assert "atmosphere.scale_height_ft" in fields
    assert not [f for f in fields if f.startswith(("numerics.", "classifier.", "earth.")) or f.endswith(".mach")]


def test_memory_estimate_of_the_shipped_campaigns_fits():
    for name in ("baseline-tolerances.yaml", "tight-tolerances.yaml"):
        campaign, vehicle = load_campaign(CONFIGS / name, ["samples=1000000"])
        need = memory_estimate(campaign, vehicle, jobs=2)
        # a 1,000,000-vehicle run peaks near 0.9 GB (README); the estimate is an upper bound of that order
        assert 0.5 * GIB < need["peak"] < 4 * GIB < available_memory_bytes()


def test_limit_names_the_phase(tmp_path):
    path = write_campaign(tmp_path, set={"numerics.roll_step_s": 1e-2}, tables=[], tolerances={
        "mass.mass_slug": {"dist": "lognormal", "median": 2.7, "sigma": 0.01}})  # fmt: skip
    campaign, vehicle = load_campaign(path)
    need = memory_estimate(campaign, vehicle)
    assert need["trajectories_per_worker"] == 512 and need["peak"] == need["chunks"]
    from tolerance.specs.limits import check_memory

    with pytest.raises(SpecError, match="512 trajectories"):
        check_memory(campaign, vehicle, limit=need["peak"] / 2)
