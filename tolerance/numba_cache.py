"""Where numba caches the compiled kernels: a folder named by the kernels' source.

numba checks a cached kernel against the modification time and size of the one file that
defines it, not of the files whose helpers and constants it inlines (point_mass.py into
trajectory.py, roll.py's rows into roll_fused.py, ...). After an update that changes such a
helper and not the kernel's own file (a `git pull` of an editable install), numba would load
the kernel compiled from the old helper: the old physics, or a crash when a block size moved.
So, unless the user has chosen NUMBA_CACHE_DIR, the cache goes to a folder named by a hash of
every source file of the package that uses numba: a change to any of them starts a new cache,
which compiles once; the other files (specs, CLI, reports) do not enter the hash.

Set just before numba's first import (tolerance.simd's finder calls `key_cache_by_source`):
numba reads NUMBA_CACHE_DIR when it is imported, and the workers a run starts inherit it.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
MARK = b"numba"  # a file that names numba may hold a kernel or a helper one inlines


def source_key(package: Path = PACKAGE) -> str:
    """A hash of the path and text of every .py file under `package` that names numba."""
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        text = path.read_bytes()
        if MARK in text:
            digest.update(str(path.relative_to(package)).encode() + b"\0" + text + b"\0")
    return digest.hexdigest()[:16]


def cache_folder(package: Path = PACKAGE) -> Path:
    """The cache folder for this source: beside numba's own in the package's __pycache__."""
    return package / "__pycache__" / f"numba-{source_key(package)}"


def key_cache_by_source() -> None:
    """NUMBA_CACHE_DIR to cache_folder(), unless the user has set it. An unwritable folder
    leaves numba to its own fallbacks (it caches where it can)."""
    if "NUMBA_CACHE_DIR" not in os.environ:
        os.environ["NUMBA_CACHE_DIR"] = str(cache_folder())
