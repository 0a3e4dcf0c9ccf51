"""Writing a report folder: figures to PNG bytes, and the whole folder swapped into place.

A report is made in memory first (every figure rendered, the page filled in), then written
to a staging folder beside the target and renamed over it: a reader sees the old report or
the new one, never a page whose images are missing or half-written.
"""

from __future__ import annotations

import io
import json
import os
import shutil
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from tolerance.specs.loading import SpecError

MARKER = "report.json"  # every folder this module writes holds it; it says what made the folder
DPI = 100


def png_bytes(fig: Figure, dpi: int = DPI) -> bytes:
    """The figure as PNG, rendered by Agg whatever backend the session uses; no date or
    version in the metadata, so the same figure gives the same bytes."""
    FigureCanvasAgg(fig)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, metadata={"Software": None})
    return buffer.getvalue()


def check_target(out: Path) -> Path:
    """`out` if a report may be written there (called first, to refuse before any work):
    a SpecError for a file, or for a non-empty folder this module did not write, since a
    report replaces its folder whole and must never delete a user's files."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SpecError(f"--out {out} is a file, not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / MARKER).is_file():
        raise SpecError(f"--out {out}: the folder is not empty and holds no {MARKER} (not a report): choose another folder")
    return out


def publish(out: Path, files: dict[str, bytes], record: dict) -> None:
    """Replace folder `out` by `files` (name -> bytes) plus MARKER holding `record`."""
    out = check_target(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = out.parent / f".{out.name}.staging-{os.getpid()}"
    old = out.parent / f".{out.name}.old-{os.getpid()}"
    try:
        staging.mkdir()
        for name, data in {**files, MARKER: (json.dumps(record, indent=2, sort_keys=True) + "\n").encode()}.items():
            (staging / name).write_bytes(data)
        if out.exists():
            os.replace(out, old)
        try:
            os.replace(staging, out)
        except OSError:
            if old.exists():
                os.replace(old, out)
            raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
        shutil.rmtree(old, ignore_errors=True)
