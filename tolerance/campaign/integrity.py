"""A finished run's files bound to its manifest, and the figures read from them checked for
consistency: what the gate and the report trust is only what `tolerance run` wrote.

When a run completes, its manifest records `file_digests`: the sha256 and the size of every
file of its `files` list (seal). A reader (checked_run, read_table) takes the bytes once,
compares them with the record, and parses those very bytes, so a file flipped, truncated,
swapped for another run's or replaced between the check and the read is refused by name
(exit 2). Beyond the bytes, checked_run tests what a verdict rests on: the config hash of the
campaign and vehicle the manifest holds, the manifest's gate, name and samples against that
campaign, the truth block present exactly when the campaign ran a truth model, and
0 <= ci_low <= p <= ci_high <= 1, strata sizes summing to the samples and truth runs summing
to `truth_lockin.runs` in lockin.parquet.
"""

from __future__ import annotations

import hashlib
import math
import os
import stat
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from tolerance.campaign import lockin_table as lt
from tolerance.campaign import store
from tolerance.campaign.designs import design_of
from tolerance.specs.campaign import CampaignSpec
from tolerance.specs.loading import SpecError

DIGESTS = "file_digests"  # manifest key: {file name: {"sha256": hex, "bytes": size}}
BLOCK = 1 << 20  # bytes read at a time when hashing


def file_digest(path: Path) -> dict:
    """{"sha256", "bytes"} of a file, read in blocks."""
    sha, size = hashlib.sha256(), 0
    with open(path, "rb") as f:
        while block := f.read(BLOCK):
            sha.update(block)
            size += len(block)
    return {"sha256": sha.hexdigest(), "bytes": size}


def seal(manifest: dict, run_dir: Path) -> dict:
    """The manifest of a completing run with the digest of every file it lists (called just
    before it is written with status complete)."""
    manifest[DIGESTS] = {name: file_digest(Path(run_dir) / name) for name in manifest["files"]}
    return manifest


def _damaged(path: Path, why: str) -> SpecError:
    return SpecError(
        f"{path} {why}: it is not the file this run wrote (damaged, truncated or replaced after the run); "
        f"the run directory cannot be trusted: run the campaign again (or restore the file)"
    )


def verified_bytes(run_dir: Path, manifest: dict, name: str, keep: bool = True) -> bytes | None:
    """The bytes of `name`, checked against the manifest's digest before any is parsed (only
    a regular file, no larger than its record says); None when not `keep` (hashed only)."""
    path = Path(run_dir) / name
    record = (manifest.get(DIGESTS) or {}).get(name)
    if not isinstance(record, dict) or not isinstance(record.get("bytes"), int) or not isinstance(record.get("sha256"), str):
        raise SpecError(
            f"{Path(run_dir) / store.MANIFEST} records no sha256 and size of {name} ({DIGESTS}): the manifest is damaged "
            "or was made by an older version of tolerance; run the campaign again"
        )
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError as exc:
        raise _damaged(path, f"cannot be opened ({exc.strerror or exc}; a symbolic link is refused)") from None
    with os.fdopen(fd, "rb") as f:
        info = os.fstat(f.fileno())
        if not stat.S_ISREG(info.st_mode):
            raise _damaged(path, "is not a regular file")
        if info.st_size != record["bytes"]:
            raise _damaged(path, f"has {info.st_size:,} bytes where its manifest records {record['bytes']:,}")
        sha, kept = hashlib.sha256(), []
        while block := f.read(BLOCK):
            sha.update(block)
            if keep:
                kept.append(block)
    if sha.hexdigest() != record["sha256"]:
        raise _damaged(path, "differs from the sha256 its manifest records")
    return b"".join(kept) if keep else None


def read_table(run_dir: Path, manifest: dict, name: str, columns: list[str] | None = None) -> pd.DataFrame:
    """A parquet file of the run, verified (verified_bytes) and parsed from those bytes."""
    data = verified_bytes(run_dir, manifest, name)
    path = Path(run_dir) / name
    try:
        source = pa.BufferReader(data)
        names = pq.read_schema(source).names
        missing = [c for c in columns or () if c not in names]
        if missing:
            raise SpecError(f"{path} lacks the columns {missing}: it was made by another version of tolerance")
        return pq.read_table(pa.BufferReader(data), columns=columns).to_pandas()
    except (OSError, pa.ArrowException, ValueError) as exc:
        raise SpecError(f"{path} is not readable parquet ({str(exc).splitlines()[0][:200]})") from None


@dataclass(frozen=True)
class CheckedRun:
    """A complete run whose files match its manifest: the manifest, its campaign, and
    lockin.parquet as the run wrote it."""

    manifest: dict
    campaign: CampaignSpec
    tables: pd.DataFrame


def checked_run(run_dir: Path) -> CheckedRun:
    """The complete run in run_dir, every file of its manifest verified and its figures
    consistent; else a SpecError naming the file and what is wrong."""
    run_dir = Path(run_dir)
    manifest = store.complete_run(run_dir)
    where = run_dir / store.MANIFEST
    campaign = _checked_inputs(manifest, where)
    files = [str(name) for name in manifest["files"]]
    for name in (store.SAMPLES, store.LOCKIN):
        if name not in files:
            raise SpecError(f"{where} does not list {name} among its files: the manifest is damaged; run the campaign again")
    for name in files:
        if name != store.LOCKIN:
            verified_bytes(run_dir, manifest, name, keep=False)
    tables = read_table(run_dir, manifest, store.LOCKIN)
    _check_blocks(manifest, campaign, where)
    _check_tables(tables, manifest, campaign, run_dir / store.LOCKIN)
    return CheckedRun(manifest, campaign, tables)


def _checked_inputs(manifest: dict, where: Path) -> CampaignSpec:
    """The campaign of the manifest, after its config hash and the copies of its name, samples
    and gate in the manifest are checked against it."""
    spec, vehicle = manifest.get("campaign_spec"), manifest.get("vehicle_spec")
    if not isinstance(spec, dict) or not isinstance(vehicle, dict):
        raise SpecError(f"{where} holds no campaign_spec and vehicle_spec: it is damaged or older than this tolerance; run again")
    if store.canonical_hash(spec, vehicle) != manifest["config_hash"]:
        raise SpecError(
            f"{where}: its config_hash does not match the campaign and vehicle it records: the manifest was changed "
            "after the run; run the campaign again"
        )
    campaign, _ = store.run_inputs(manifest)
    copies = {"campaign": campaign.name, "samples": campaign.samples, "gate": spec.get("gate")}
    for key, value in copies.items():
        if manifest.get(key) != value:
            raise SpecError(f"{where}: `{key}` is {manifest.get(key)!r} but the campaign it records has {value!r}; the manifest is damaged")
    return campaign


def _check_blocks(manifest: dict, campaign: CampaignSpec, where: Path) -> None:
    """The lockin block of the method the campaign ran, and a truth block exactly when it ran
    a truth model (never a silent change of fidelity)."""
    lock, truth = manifest.get("lockin"), manifest.get("truth_lockin", "absent")
    if not isinstance(lock, dict):
        raise SpecError(f"{where} has no `lockin` block (a mapping) though it says complete: the manifest is damaged; run again")
    if lock.get("method") != campaign.method:
        raise SpecError(f"{where}: lockin.method {lock.get('method')!r} is not what the campaign ran ({campaign.method}); damaged")
    model = design_of(campaign).truth_model(campaign)
    if model is None:
        if truth not in (None, "absent"):
            raise SpecError(f"{where} has a truth_lockin block but the campaign ran no truth runs: the manifest is damaged")
        return
    if not isinstance(truth, dict) or truth.get("model") != model or not isinstance(truth.get("runs"), int):
        shown = "missing" if truth == "absent" else "null" if truth is None else "not the truth's"
        raise SpecError(
            f"{where}: truth_lockin is {shown} but the campaign ran the truth model {model!r}: the gate will not fall "
            "back to the screen's probability; the manifest is damaged: run the campaign again"
        )


def _check_tables(tables: pd.DataFrame, manifest: dict, campaign: CampaignSpec, path: Path) -> None:
    """Every row's counts and bounds in range; the screen's overall n the samples; the truth's
    strata sizes summing to the samples and its runs to truth_lockin.runs."""
    lt.check_file(tables, path)
    check_bounds(tables, path)
    if not design_of(campaign).chunked:  # no screen over the samples (importance sampling)
        return
    screen = lt.select(tables, lt.OVERALL, campaign.models.screen)
    if len(screen) != 1 or int(screen["n"].iloc[0]) != campaign.samples:
        raise SpecError(f"{path}: the screen's overall row does not count the campaign's {campaign.samples:,} samples; it is not this run's")
    truth = manifest.get("truth_lockin")
    if not truth:
        return
    strata = lt.select(tables, lt.STRATA, truth["model"])
    if int(strata["n"].sum()) != campaign.samples or int(strata["truth_runs"].sum()) != truth["runs"]:
        raise SpecError(
            f"{path}: the strata of {truth['model']!r} hold {int(strata['n'].sum()):,} samples and {int(strata['truth_runs'].sum()):,} "
            f"truth runs where the manifest has {campaign.samples:,} and {truth['runs']:,}; it is not this run's"
        )


def check_bounds(rows: pd.DataFrame | dict, path: Path) -> None:
    """0 <= ci_low <= p_lockin <= ci_high <= 1 and 0 <= n_lockin <= n, all finite, for every row
    (a frame, or one estimate as a mapping with p_lockin, ci_low, ci_high)."""
    frame = pd.DataFrame([rows]) if isinstance(rows, dict) else rows
    values = {c: frame[c].to_numpy(dtype=float) for c in ("p_lockin", "ci_low", "ci_high")}
    low, p, high = values["ci_low"], values["p_lockin"], values["ci_high"]
    ok = np.isfinite(low) & np.isfinite(p) & np.isfinite(high) & (0 <= low) & (low <= p) & (p <= high) & (high <= 1)
    if "n" in frame and "n_lockin" in frame:
        n, k = frame["n"].to_numpy(dtype=float), frame["n_lockin"].to_numpy(dtype=float)
        ok &= (n >= 1) & (k >= 0) & (k <= n)
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        shown = ", ".join(f"{c} = {_number(frame[c].iloc[i])}" for c in lt.FIGURES if c in frame)
        raise SpecError(f"{path}: a row breaks 0 <= ci_low <= p <= ci_high <= 1 or 0 <= n_lockin <= n ({shown}); it is damaged")


def _number(value) -> str:
    value = float(value)
    return repr(value) if not math.isfinite(value) else f"{value:.6g}"
