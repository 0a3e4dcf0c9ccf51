"""The run directory: atomic files, chunk checkpoints, the manifest and the config hash.

    RUN_DIR/manifest.json        what made the run (hash, versions, seed) and its timings
    RUN_DIR/.tolerance.lock      held (flock) by the run that works in the directory
    RUN_DIR/chunks/NNNNN.arrow   one file per finished chunk (Arrow's IPC file format, atomic
                                 rename), for --resume; the folder is removed once the run is
                                 complete (--keep-chunks keeps it)
    RUN_DIR/chunks/NNNNN.json    its record: sha256, size, rows, sample range, config hash
    RUN_DIR/samples.parquet      one row per vehicle
    RUN_DIR/lockin.parquet       the probability tables (the screen's; the truth's and its strata)
    RUN_DIR/truth.parquet        the truth runs beside the screen's figures (campaigns with a truth)
    RUN_DIR/proposal.json        method importance: the final proposal and the levels

A run is complete when its manifest says so and every file it lists is there (complete_run);
chunks/ is not among them, so a run killed while its chunks are removed is still complete.
The manifest of a complete run records the sha256 and size of each of those files
(tolerance.campaign.integrity, which the gate and the report read them through).
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import re
import time
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.feather as feather
import pyarrow.parquet as pq

from tolerance import __version__
from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.loading import SpecError, flatten
from tolerance.specs.vehicle import VehicleConfig

MANIFEST = "manifest.json"
MANIFEST_BYTES = 64 * 2**20  # a manifest holds two specs and figures: a few kB
LOCK = ".tolerance.lock"  # a name of this tool's own: a user's `.lock` is never taken over
SAMPLES, LOCKIN, TRUTH = "samples.parquet", "lockin.parquet", "truth.parquet"
PROPOSAL = "proposal.json"
TOOL = "tolerance"
DEPENDENCIES = ("numpy", "scipy", "pandas", "pyarrow", "joblib", "numba", "pydantic", "PyYAML")


def config_hash(campaign: CampaignSpec, vehicle: VehicleConfig) -> str:
    """sha256 of the campaign and the resolved vehicle (after `set` and overrides)."""
    return canonical_hash(campaign.model_dump(mode="json"), vehicle.model_dump(mode="json"))


def canonical_hash(campaign: dict, vehicle: dict) -> str:
    """config_hash of the campaign and vehicle as JSON values (as a manifest records them)."""
    canonical = json.dumps({"campaign": campaign, "vehicle": vehicle}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()


def config_differences(manifest: dict, campaign: CampaignSpec, vehicle: VehicleConfig) -> list[str]:
    """What differs between the campaign and resolved vehicle a run was made from (its manifest)
    and these, one "path: old then, new now" per field by dotted path (the resolved vehicle's
    fields as "vehicle's path"); empty when the manifest does not hold them."""
    then, now = manifest.get("campaign_spec"), campaign.model_dump(mode="json")
    if not isinstance(then, dict) or not isinstance(manifest.get("vehicle_spec"), dict):
        return []
    old = flatten(then) | flatten(manifest["vehicle_spec"], "vehicle's ")
    new = flatten(now) | flatten(vehicle.model_dump(mode="json"), "vehicle's ")
    return [f"{path}: {_shown(old, path)} then, {_shown(new, path)} now"
            for path in sorted(old.keys() | new.keys()) if old.get(path, _ABSENT) != new.get(path, _ABSENT)]  # fmt: skip


_ABSENT = object()


def _shown(leaves: dict, path: str) -> str:
    return "(absent)" if path not in leaves else json.dumps(leaves[path])


RUNS = Path("runs")  # where the default output paths are


def default_out(name: str, suffix: str = "") -> Path:
    """runs/<name><suffix>, the campaign's name made one plain folder name (path separators,
    dots at its ends, spaces and control characters replaced, at most 100 characters): a default
    path stays under runs/ whatever the name holds."""
    safe = re.sub(r"[^\w.+-]+", "-", name).strip(".-")[:100].strip(".-") or "campaign"
    return RUNS / f"{safe}{suffix}"


def dependency_versions() -> dict[str, str]:
    out = {TOOL: __version__}
    for name in DEPENDENCIES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def atomic_write(path: Path, write) -> None:
    """write(tmp_path), then rename into place: readers never see a half-written file."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


TEMPORARY = re.compile(r"\.(?P<name>.+)\.\d+\.tmp")  # atomic_write's temporary files: .NAME.PID.tmp
RUN_FILES = (MANIFEST, SAMPLES, LOCKIN, TRUTH, PROPOSAL)  # what a run writes into its directory
# What it writes into chunks/ (chunk_path, record_path), and the parquet checkpoints of its versions
# before the Arrow ones (a --resume recomputes such a chunk, and the folder's removal takes it).
CHUNK_FILE = re.compile(r"\d{5}\.(arrow|json|parquet)")


def is_temporary(path: Path) -> bool:
    """path is a temporary file of atomic_write of one of the run's own files (only those are
    swept: a user's `.draft.tmp` is not the tool's)."""
    match = TEMPORARY.fullmatch(path.name)
    if match is None:
        return False
    return CHUNK_FILE.fullmatch(match["name"]) is not None if path.parent.name == "chunks" else match["name"] in RUN_FILES


def sweep_temporaries(run_dir: Path) -> None:
    """Remove the temporary files of atomic_write that a killed run left behind."""
    for folder in (run_dir, run_dir / "chunks"):
        if folder.is_dir():
            for tmp in folder.iterdir():
                if is_temporary(tmp) and tmp.is_file():
                    tmp.unlink(missing_ok=True)


def holds_results(run_dir: Path) -> bool:
    """run_dir has files of a run, or anybody else's (not only its lock and a killed run's temporaries)."""
    return any(p.name != LOCK and not is_temporary(p) for p in Path(run_dir).iterdir())


def dictionary_columns(schema: pa.Schema) -> list[str]:
    """The columns worth parquet's dictionary encoding: all but the floating-point ones, whose
    values hardly repeat (encoding them plain writes a sample table 3x faster, and smaller)."""
    return [f.name for f in schema if not pa.types.is_floating(f.type)]


def write_parquet(frame: pd.DataFrame, path: Path) -> None:
    table = pa.Table.from_pandas(frame, preserve_index=False)
    atomic_write(path, lambda tmp: pq.write_table(table, tmp, use_dictionary=dictionary_columns(table.schema)))


def write_json(payload: dict, path: Path) -> None:
    atomic_write(path, lambda tmp: tmp.write_text(json.dumps(payload, indent=2, sort_keys=True) + "\n"))


def chunk_path(run_dir: Path, index: int) -> Path:
    return run_dir / "chunks" / f"{index:05d}.arrow"


def read_manifest(run_dir: Path) -> dict:
    """The manifest of a run directory made by this tool, or a SpecError saying why not."""
    path = Path(run_dir) / MANIFEST
    if not Path(run_dir).is_dir():
        raise SpecError(f"{run_dir} is not a directory")
    if not path.is_file():
        raise SpecError(f"{run_dir} is not a tolerance run directory: it has no {MANIFEST}")
    if path.stat().st_size > MANIFEST_BYTES:
        raise SpecError(f"{path} is larger than {MANIFEST_BYTES // 2**20} MiB: not a manifest of tolerance; the run directory is corrupt")
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError, RecursionError) as exc:
        raise SpecError(f"{path} is unreadable or not JSON ({str(exc)[:200]}); the run directory is corrupt") from None
    if not isinstance(manifest, dict) or manifest.get("tool") != TOOL or "config_hash" not in manifest:
        raise SpecError(f"{path} was not written by tolerance (no tool/config_hash entry)")
    for key, kind in (("config_hash", str), ("versions", dict), ("status", str)):
        if key in manifest and not isinstance(manifest[key], kind):
            raise SpecError(f"{path}: `{key}` is a {type(manifest[key]).__name__}, not a {kind.__name__}; the manifest is damaged")
    return manifest


def complete_run(run_dir: Path) -> dict:
    """The manifest of a finished run, the one test of completeness (gate and report): status
    complete, the keys a verdict needs, and every file of its `files` list present."""
    run_dir = Path(run_dir)
    manifest = read_manifest(run_dir)
    if manifest.get("status") != "complete":
        raise SpecError(f"{run_dir}: the run is not complete (status {manifest.get('status')!r}); finish it with --resume")
    for key, kind in (("config_hash", str), ("campaign", str), ("gate", dict), ("files", list)):
        if not isinstance(manifest.get(key), kind):
            raise SpecError(
                f"{run_dir / MANIFEST} has no usable `{key}` entry (a {kind.__name__} is expected): the run directory "
                "is damaged or was made by an older version of tolerance; run the campaign again"
            )
    missing = [name for name in manifest["files"] if not (run_dir / str(name)).is_file()]
    if missing:
        raise SpecError(f"{run_dir} lacks {', '.join(map(str, missing))} that its manifest lists: the run directory is incomplete")
    return manifest


def run_inputs(manifest: dict) -> tuple[CampaignSpec, VehicleConfig]:
    """The campaign and resolved vehicle a run was made from, as its manifest records them."""
    try:
        return CampaignSpec.model_validate(manifest["campaign_spec"]), VehicleConfig.model_validate(manifest["vehicle_spec"])
    except (KeyError, ValueError) as exc:
        raise SpecError(f"the run's manifest does not hold a usable campaign and vehicle ({exc})") from None


@contextmanager
def run_lock(run_dir: Path):
    """Hold RUN_DIR/.lock (an exclusive flock, released when the process ends, however it
    ends) for the block; SpecError naming the holder's pid when another process holds it."""
    fd = os.open(Path(run_dir) / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise _in_use(run_dir, fd) from None
        record = f"{os.getpid():>12}\n".encode()  # one write of fixed width: never read half-written
        os.pwrite(fd, record, 0)
        os.ftruncate(fd, len(record))
        yield
    finally:
        os.close(fd)


def refuse_if_locked(run_dir: Path) -> None:
    """SpecError naming the pid of a run that holds run_dir's lock now (one that is still
    running); nothing if none does. Creates nothing."""
    try:
        fd = os.open(Path(run_dir) / LOCK, os.O_RDWR)
    except FileNotFoundError:
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise _in_use(run_dir, fd) from None
    finally:
        os.close(fd)  # releases the lock if it was taken here


def _in_use(run_dir: Path, fd: int) -> SpecError:
    return SpecError(f"{run_dir} is in use by another tolerance run (pid {_holder(fd)}): wait for it to end, or choose another --out")


def _holder(fd: int) -> str:
    """The pid the lock's holder wrote (it writes it just after taking the lock)."""
    for _ in range(20):
        text = os.pread(fd, 32, 0).decode(errors="replace").strip()
        if text:
            return text
        time.sleep(0.05)
    return "unknown"


def record_path(chunk: Path) -> Path:
    return chunk.with_suffix(".json")


def write_chunk(frame: pd.DataFrame, path: Path, start: int, stop: int, digest: str) -> None:
    """The chunk's file, then its record (each atomic): a chunk without a record, or whose bytes
    differ from it, is never used (chunk_problem). Arrow's IPC format, uncompressed: a checkpoint
    is written and read back without encoding, and only samples.parquet, made of them, is."""
    table = pa.Table.from_pandas(frame, preserve_index=False)
    atomic_write(path, lambda tmp: feather.write_feather(table, tmp, compression="uncompressed"))
    data = path.read_bytes()
    record = {"sha256": hashlib.sha256(data).hexdigest(), "bytes": len(data), "rows": len(frame),
              "first_sample": start, "last_sample": stop - 1, "config_hash": digest}  # fmt: skip
    write_json(record, record_path(path))


def chunk_problem(path: Path, start: int, stop: int, digest: str) -> str | None:
    """Why the checkpoint of samples [start, stop) at `path` cannot be used; None if it can."""
    try:
        record = json.loads(record_path(path).read_text())
    except FileNotFoundError:
        return f"it has no record {record_path(path).name}"
    except (OSError, ValueError, RecursionError) as exc:
        return f"its record is unreadable ({str(exc)[:200]})"
    if not isinstance(record, dict):
        return "its record is not a JSON object"
    wanted = {"rows": stop - start, "first_sample": start, "last_sample": stop - 1, "config_hash": digest}
    for key, value in wanted.items():
        if record.get(key) != value:
            return f"its record has {key} = {record.get(key)!r} where this run needs {value!r}"
    try:
        data = path.read_bytes()
    except OSError as exc:
        return f"it cannot be read ({exc.strerror or exc})"
    if len(data) != record.get("bytes") or hashlib.sha256(data).hexdigest() != record.get("sha256"):
        return "its bytes differ from its record (sha256): it was changed or damaged after it was written"
    return None


def remove_chunks(run_dir: Path) -> None:
    """Remove RUN_DIR/chunks of a complete run (its manifest says so first: the run stays
    complete if this is stopped half-way): the chunks, their records and temporaries, then the
    folder; a file of anybody else's stays, and so does the folder (OSError, left to the caller)."""
    folder = Path(run_dir) / "chunks"
    if not folder.is_dir() or folder.is_symlink():
        return
    for path in folder.iterdir():
        if (CHUNK_FILE.fullmatch(path.name) or is_temporary(path)) and path.is_file() and not path.is_symlink():
            path.unlink()
    folder.rmdir()


def discard_chunk(path: Path) -> None:
    """Remove a chunk file and its record before the chunk is recomputed; a folder (or any
    other non-file) in their place is moved aside to NAME.damaged, never deleted."""
    for item in (path, record_path(path)):
        if item.is_symlink() or item.is_file():
            item.unlink()
        elif item.exists():
            os.replace(item, item.with_name(f"{item.name}.damaged"))


@contextmanager
def concatenated_chunks(paths: list[Path], out: Path):
    """The chunk files, in order, as one frame (the samples), while a thread writes them into
    one parquet file `out` (atomic; the frame is its contents, not read back, and what the
    caller computes from it overlaps the write, which releases the interpreter). On leaving,
    the write is over: `out` is whole, or absent and its error raised."""
    tables = []
    for path in paths:
        try:
            tables.append(feather.read_table(path))
        except (OSError, pa.ArrowException) as exc:
            raise SpecError(f"checkpoint {path} became unreadable ({exc}); run again with --resume to recompute it") from None

    def write(tmp: Path) -> None:
        with pq.ParquetWriter(tmp, tables[0].schema, use_dictionary=dictionary_columns(tables[0].schema)) as writer:
            for table in tables:
                writer.write_table(table)

    with ThreadPoolExecutor(1, thread_name_prefix="tolerance-write-samples") as pool:  # left only once the write is over
        written = pool.submit(atomic_write, out, write)
        yield pa.concat_tables(tables).to_pandas()
    written.result()  # its error, when the caller had none
