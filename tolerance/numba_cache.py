"""Where numba caches the compiled kernels: a folder named by the kernels' source, filled on
its first use from the kernels an install carries when they were compiled from that source.

numba checks a cached kernel against the one file that defines it, not the files whose
helpers and constants it inlines (point_mass.py into trajectory.py, roll.py's rows into
roll_fused.py, ...). After an update that changes such a helper and not the kernel's own file
(a `git pull` of an editable install), numba would load the kernel compiled from the old
helper: the old physics, or a crash when a block size moved. So, unless the user has chosen
NUMBA_CACHE_DIR, the cache goes to a folder named by a hash of the kernels' sources (every file
of the package that compiles with numba or lies in physics/, and the package's modules they
import, whose constants a kernel may freeze): a change to any of them starts a new cache, which
compiles once; the other files (the CLI, campaigns, reports) do not enter the hash.

The carried kernels (CARRIED, one archive per canonical target of tolerance.simd, made by
scripts/carry_kernels.py) are numba's cache files of a run's kernels with the hash, numba,
Python and target they were compiled for. When a new cache folder is made and an archive
matches all four, its files are unpacked into it, each where numba looks for the kernels of
its source file; numba then loads them as its own (it checks each file's content, and the
target is part of its key). Otherwise the archive is left alone and the kernels compile.

Set just before numba's first import (tolerance.simd's finder calls `key_cache_by_source`):
numba reads NUMBA_CACHE_DIR when it is imported, and the workers a run starts inherit it.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import re
import sys
import tarfile
from importlib import metadata
from pathlib import Path

PACKAGE = Path(os.path.abspath(__file__)).parent  # as Python names its files, which numba's cache paths follow
MARK = b"njit"  # a file that names njit compiles kernels or helpers that others inline
KERNELS = "physics"  # the subpackage of the kernels, whose every file enters the hash
IMPORT = rb"^\s*from %s\.([\w.]+) import|^\s*import %s\.([\w.]+)"  # of a module of the package (its name)
CARRIED = PACKAGE / "kernels"  # the carried kernels: <NUMBA_CPU_NAME>.tar.xz
MANIFEST = "carried.json"  # in an archive: what its kernels were compiled from and for


def kernel_sources(package: Path = PACKAGE) -> list[Path]:
    """The files the compiled kernels may depend on: every .py file under `package` that names
    njit or lies in its KERNELS folder, and the package's modules these import, at any depth."""
    found = {p for p in package.rglob("*.py") if MARK in p.read_bytes() or p.relative_to(package).parts[0] == KERNELS}
    todo, imports = list(found), re.compile(IMPORT % (package.name.encode(), package.name.encode()), re.M)
    while todo:
        for names in imports.findall(todo.pop().read_bytes()):
            module = package.joinpath(*b"".join(names).decode().split("."))
            for path in (module.with_suffix(".py"), module / "__init__.py"):
                if path.is_file() and path not in found:
                    found.add(path)
                    todo.append(path)
    return sorted(found)


def source_key(package: Path = PACKAGE) -> str:
    """A hash of the path and text of kernel_sources(package)."""
    digest = hashlib.sha256()
    for path in kernel_sources(package):
        digest.update(str(path.relative_to(package)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def cache_folder(package: Path = PACKAGE) -> Path:
    """The cache folder for this source: beside numba's own in the package's __pycache__."""
    return package / "__pycache__" / f"numba-{source_key(package)}"


def key_cache_by_source() -> None:
    """NUMBA_CACHE_DIR to cache_folder(), unless the user has set it, with the carried kernels
    in it when they match (carry_in). An unwritable folder leaves numba to its own fallbacks
    (it caches where it can)."""
    if "NUMBA_CACHE_DIR" not in os.environ:
        folder = cache_folder()
        os.environ["NUMBA_CACHE_DIR"] = str(folder)
        if not folder.exists():
            carry_in(folder)


def numba_subfolder(directory: Path) -> str:
    """The folder under NUMBA_CACHE_DIR where numba caches the kernels of the files in
    `directory`: its name and a hash of its path (numba.core.caching._CacheLocator's
    get_suitable_cache_subpath)."""
    return f"{directory.name}_{hashlib.sha1(str(directory).encode()).hexdigest()}"


def target_now(package: Path = PACKAGE) -> dict:
    """What a carried archive must match in this process (before numba is imported): the
    source's hash, numba's version, Python's and the target tolerance.simd chose."""
    return {"source_key": source_key(package), "numba": metadata.version("numba"),
            "python": f"py{sys.version_info[0]}{sys.version_info[1]}", "cpu_name": os.environ.get("NUMBA_CPU_NAME"),
            "cpu_features": os.environ.get("NUMBA_CPU_FEATURES")}  # fmt: skip


def carry_in(folder: Path, package: Path = PACKAGE, carried: Path = CARRIED) -> int:
    """Unpack the carried archive of this process's target into `folder` when it matches
    target_now(); the number of files unpacked (0: none matched, or it could not be written)."""
    archive = carried / f"{os.environ.get('NUMBA_CPU_NAME')}.tar.xz"
    if not archive.is_file():
        return 0
    try:
        with tarfile.open(archive) as tar:
            if json.load(tar.extractfile(MANIFEST)) != target_now(package):
                return 0
            members = [m for m in tar.getmembers() if m.isfile() and m.name != MANIFEST]
            for member in members:
                relative = Path(member.name)
                destination = folder / numba_subfolder(package / relative.parent) / relative.name
                destination.parent.mkdir(parents=True, exist_ok=True)
                partial = destination.with_name(f".{destination.name}.{os.getpid()}")
                partial.write_bytes(tar.extractfile(member).read())
                os.replace(partial, destination)  # whole or absent, for a run that starts beside this one
    except (OSError, KeyError, ValueError, tarfile.TarError):
        return 0
    return len(members)


def carry_out(cache: Path, archive: Path, target: dict, package: Path = PACKAGE) -> int:
    """Pack numba's cache files of the package's kernels in `cache` (a NUMBA_CACHE_DIR of
    this source and target) into `archive`, with `target` as its manifest; the files packed."""
    folders = {numba_subfolder(d): d.relative_to(package) for d in [package, *package.rglob("*")] if d.is_dir()}
    packed = 0
    with tarfile.open(archive, "w:xz") as tar:
        manifest = json.dumps(target, indent=1).encode()
        info = tarfile.TarInfo(MANIFEST)
        info.size = len(manifest)
        tar.addfile(info, io.BytesIO(manifest))
        for sub in sorted(p for p in cache.iterdir() if p.name in folders):
            for path in sorted(sub.iterdir()):
                if path.suffix in (".nbi", ".nbc"):
                    tar.add(path, arcname=str(folders[sub.name] / path.name), filter=_anonymous)
                    packed += 1
    return packed


def _anonymous(info: tarfile.TarInfo) -> tarfile.TarInfo:
    """A member without the builder's names, ids and times (the archive depends on its files only)."""
    info.uid = info.gid = 0
    info.uname = info.gname = ""
    info.mtime = 0
    return info
