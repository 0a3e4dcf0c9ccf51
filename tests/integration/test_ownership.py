"""The tool deletes and overwrites only what it made: a default output path stays under runs/
whatever the campaign's name holds, a user's `.lock` or `.draft.tmp` is never taken for the
run's, a file of theirs in chunks/ survives the chunks' removal, and a folder where a chunk or
its record should be is recomputed like any damaged chunk (moved aside, not deleted)."""

import json
import os

import pandas as pd
import pytest

from tolerance.campaign import store
from tolerance.cli import main
from tolerance.specs.campaign import SEED_BLOCK

from .test_campaign import run, write_campaign


def tree(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.mark.parametrize("name", ["../../escaped", "/tmp/absolute-escape", "..", "a/../../b"])
def test_a_default_output_path_stays_under_runs(tmp_path, monkeypatch, capsys, name):
    work = tmp_path / "work"
    work.mkdir()
    config = write_campaign(tmp_path, name=f"{abs(hash(name))}.yaml", samples=SEED_BLOCK, chunk_size=SEED_BLOCK, tables=[])
    data = config.read_text().replace("name: test-campaign", f"name: {json.dumps(name)}")
    config.write_text(data)
    before = tree(tmp_path)
    monkeypatch.chdir(work)
    assert main(["run", str(config), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["run_dir"]
    assert os.path.realpath(out).startswith(str(work / "runs") + os.sep)
    assert [p for p in tree(tmp_path) if p not in before and not p.startswith("work/runs")] == []
    assert not os.path.exists("/tmp/absolute-escape")


def test_a_users_lock_and_temporary_file_are_not_the_runs(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / ".lock").write_text("my lock")
    (out / ".draft.tmp").write_text("my draft")
    config = write_campaign(tmp_path, samples=SEED_BLOCK, chunk_size=SEED_BLOCK, tables=[])
    assert main(["run", str(config), "--out", str(out)]) == 2
    assert "not empty" in capsys.readouterr().err
    assert tree(out) == [".draft.tmp", ".lock"] and (out / ".lock").read_text() == "my lock"


def test_the_sweep_and_the_chunks_removal_touch_only_the_tools_names(tmp_path):
    run_dir = tmp_path / "run"
    (run_dir / "chunks").mkdir(parents=True)
    ours = [run_dir / ".manifest.json.4242.tmp", run_dir / "chunks" / ".00001.arrow.17.tmp"]
    theirs = [run_dir / ".draft.tmp", run_dir / ".notes.txt.12.tmp", run_dir / "chunks" / ".mine.5.tmp"]
    for path in ours + theirs:
        path.write_text("x")
    store.sweep_temporaries(run_dir)
    assert [p.exists() for p in ours + theirs] == [False, False, True, True, True]
    (run_dir / "chunks" / "00000.arrow").write_text("chunk")
    (run_dir / "chunks" / "00000.json").write_text("{}")
    (run_dir / "chunks" / "00001.parquet").write_text("a chunk of the versions before the Arrow ones")
    with pytest.raises(OSError):  # chunks/ keeps the user's file, so it stays
        store.remove_chunks(run_dir)
    assert tree(run_dir / "chunks") == [".mine.5.tmp"]


@pytest.mark.parametrize("which", ["00000.arrow", "00000.json"])
def test_a_folder_in_place_of_a_chunk_or_record_is_recomputed(tmp_path, capsys, which):
    config = write_campaign(tmp_path, samples=2 * SEED_BLOCK, chunk_size=SEED_BLOCK, tables=[])
    out = tmp_path / "run"
    run(config, out, keep_chunks=True)
    samples = pd.read_parquet(out / "samples.parquet")
    manifest = json.loads((out / "manifest.json").read_text())
    (out / "manifest.json").write_text(json.dumps({**manifest, "status": "running"}))  # as if killed before the end
    (out / "chunks" / which).unlink()
    (out / "chunks" / which / "inside").mkdir(parents=True)
    assert main(["run", str(config), "--out", str(out), "--resume", "--keep-chunks"]) == 0
    err = capsys.readouterr().err
    assert "is recomputed" in err and "00000.arrow" in err
    pd.testing.assert_frame_equal(pd.read_parquet(out / "samples.parquet"), samples)
    assert (out / "chunks" / f"{which}.damaged" / "inside").is_dir()  # moved aside, not deleted
    assert main(["gate", str(out)]) in (0, 1)
