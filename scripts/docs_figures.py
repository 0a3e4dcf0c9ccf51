"""Run the commands behind every figure of README.md and docs/*.md, record what they print in
docs/figures.json, and print the docs' quotes again from the record.

    python scripts/docs_figures.py                 # every figure but the expensive and the timings
    python scripts/docs_figures.py --only speed    # the timings (on a quiet machine)
    python scripts/docs_figures.py --only expensive
    python scripts/docs_figures.py --only baseline critical-console
    python scripts/docs_figures.py --all           # everything (hours)
    python scripts/docs_figures.py --check         # the docs against the record, nothing run
    python scripts/docs_figures.py --list
    python scripts/docs_figures.py --untied        # numbers tied to nothing, by doc (--untied README.md: each)

A figure is selected by its id or one of its groups (quick, expensive, speed, jsbsim). Every run
is deterministic from the campaigns' seeds; timings name the CPU and instruction set they ran on.
How the docs tie a number to a figure: scripts/figures/quotes.py.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

from figures import quotes
from figures.figure import DERIVED, EXPENSIVE, SPEED
from figures.registry import BY_ID, FIGURES
from figures.runner import FigureError, Run, machine, scratch


def selected(names: list[str] | None, everything: bool) -> list:
    if everything:
        return list(FIGURES)
    if not names:
        return [f for f in FIGURES if not {EXPENSIVE, SPEED} & set(f.groups)]
    unknown = [n for n in names if n not in BY_ID and not any(n in f.groups for f in FIGURES)]
    if unknown:
        sys.exit(f"docs_figures: no figure or group {', '.join(unknown)} (--list shows them)")
    return [f for f in FIGURES if f.id in names or set(names) & set(f.groups)]


def record_one(figure) -> dict:
    """Run one figure in a fresh scratch directory; its record entry."""
    holder = scratch()
    started = time.perf_counter()
    try:
        entry = figure.run(Run(Path(holder.name)), quotes.load_record())
    finally:
        holder.cleanup()
    return entry | {"machine": machine(), "recorded_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
                    "seconds": round(time.perf_counter() - started, 1)}  # fmt: skip


def save(name: str, entry: dict) -> None:
    """Put one figure into the record (under a lock: two runs of this script may record at once)."""
    with open(quotes.RECORD.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        record = quotes.load_record()
        record["figures"][name] = entry
        kept = {k: v for k, v in sorted(record["figures"].items()) if k in BY_ID}  # a figure no longer defined goes
        record = {"refresh": quotes.REFRESH, "figures": kept}
        quotes.RECORD.write_text(json.dumps(record, indent=1, ensure_ascii=False) + "\n")


def untied(docs: list[str]) -> int:
    """The numbers of the docs tied to no figure and exempt by no region: by doc, most first; a
    named doc's one a line."""
    found = {p.relative_to(quotes.ROOT).as_posix(): quotes.scan(p)[2] for p in quotes.doc_files()}
    for name in docs:
        for number in found.get(name, []):
            print(f"{name}:{number.line}: {number.printed}  (after {number.context!r})")
    if not docs:
        for name, numbers in sorted(found.items(), key=lambda item: -len(item[1])):
            print(f"{len(numbers):6,d}  {name}")
        print(f"{sum(map(len, found.values())):6,d}  in all")
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", nargs="+", metavar="ID", help="figures or groups to run")
    parser.add_argument("--all", action="store_true", help="every figure, the expensive and the timings too")
    parser.add_argument("--check", action="store_true", help="check the docs against the record; run nothing")
    parser.add_argument("--no-write", action="store_true", help="record, but leave the docs as they are")
    parser.add_argument("--list", action="store_true", help="the figures, their groups and models")
    parser.add_argument("--untied", nargs="*", metavar="DOC", help="count the numbers tied to nothing by doc (or list a doc's)")
    args = parser.parse_args()
    if args.untied is not None:
        return untied(args.untied)
    if args.list:
        for f in FIGURES:
            print(f"{f.id:40s} {','.join(f.groups) or '-':18s} {f.model}")
        return 0
    if not args.check:
        failed = []
        chosen = selected(args.only, args.all)
        chosen += [f for f in FIGURES if DERIVED in f.groups and f not in chosen]  # recomputed every time
        for figure in chosen:
            if DERIVED in figure.groups and not set(figure.after) <= set(quotes.load_record()["figures"]):
                continue
            print(f"{figure.id} ({figure.model}) ...", flush=True)
            try:
                entry = record_one(figure)
            except (FigureError, ValueError, KeyError, OSError) as exc:
                failed.append(figure.id)
                print(f"  failed: {exc}", file=sys.stderr)
                continue
            save(figure.id, entry)
            print(f"  {entry['seconds']} s", flush=True)
        if failed:
            print(f"docs_figures: not recorded: {' '.join(failed)}", file=sys.stderr)
        if not args.no_write:
            for name in quotes.rewrite():
                print(f"rewrote {name}")
    errors = quotes.check()
    for error in errors:
        print(error, file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
