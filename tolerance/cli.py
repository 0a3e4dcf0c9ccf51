"""The `tolerance` command line. Each command parses, calls the library, and prints.

Exit codes: 0 success (and a gate's PASS), 1 a gate's FAIL verdict only, 2 every error and bad
input (one paragraph on stderr that says what to do, never a traceback), 130 Ctrl-C and 143
SIGTERM (one line). See docs/reliability.md."""

from __future__ import annotations

import argparse
import errno
import gc
import json
import os
import re
import signal
import sys
import threading
import time
import traceback
import warnings
from pathlib import Path

from tolerance import api, printing
from tolerance.parser import build_parser
from tolerance.specs.errors import SpecError

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT
EXIT_TERMINATED = 128 + signal.SIGTERM
DEBUG_VARIABLE = "TOLERANCE_DEBUG"  # set: an internal error also prints its traceback


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that the command unwinds like Ctrl-C."""


def _jsonable(value):
    """numpy scalars as Python ones (np.bool_ and the integers are not JSON types); else str."""
    import numpy as np

    return value.item() if isinstance(value, np.generic) else str(value)


def emit(args: argparse.Namespace, payload: dict, lines: list[str]) -> None:
    """One JSON object with --json, else the human lines."""
    if args.json:
        print(json.dumps(payload, default=_jsonable, allow_nan=False))
    else:
        print("\n".join(lines))


def cmd_validate(args) -> int:
    from tolerance.specs.campaign_file import is_campaign
    from tolerance.specs.loading import read_yaml

    if not is_campaign(read_yaml(args.config)):
        config = api.vehicle(args.config, args.set)
        emit(args, {"valid": True, "kind": "vehicle", "config": str(args.config), "name": config.name},
             [f"{args.config}: valid vehicle config ({config.name})"])  # fmt: skip
        return 0
    campaign = api.Campaign.from_yaml(args.config, args.set)
    payload = campaign.describe()
    emit(args, payload, printing.campaign_lines(payload, campaign.spec))
    return 0


def cmd_simulate(args) -> int:
    found = api.simulate(args.config, args.model, args.set)
    if args.out:
        found.write_history(args.out)
    outcome = found.outcome
    payload = api.json_ready({"model": args.model, **{k: outcome[k] for k in outcome.index}})
    payload["roll_class"] = found.roll_class
    payload["history_file"] = args.out
    emit(args, payload, printing.simulate_lines(found.vehicle.name, payload, args.out))
    return 0


def cmd_critical(args) -> int:
    found = api.critical(args.config, args.plane, args.model, args.set)
    payload = {
        "model": args.model, "plane": found.plane, "coefficient": found.coefficient, "simulated": found.simulated,
        "criterion": found.criterion, "criterion_over_simulated": found.criterion / found.simulated,
        "bracket": list(found.bracket), "roll_class": found.roll_class, "runs": found.runs, "frame": "c.g. offset along +Y",
    }  # fmt: skip
    emit(args, payload, printing.critical_lines(args.model, found))
    return 0


def cmd_bench(args) -> int:
    try:
        sizes = [int(s) for s in args.sizes.split(",")]
    except ValueError:
        sizes = []
    if not sizes or min(sizes) < 1:
        raise SpecError(f"--sizes {args.sizes!r}: expected comma-separated whole numbers of vehicles, each at least 1")
    found = api.bench(args.config, args.model, sizes, not args.sizes_only, args.set)
    emit(args, found.figures, printing.bench_lines(args.model, found.figures, found.sections))
    return 0


def cmd_run(args) -> int:
    overrides = list(args.set or [])
    overrides += [f"samples={args.samples}"] if args.samples is not None else []
    overrides += [f"seed={args.seed}"] if args.seed is not None else []
    campaign = api.Campaign.from_yaml(args.config, overrides)
    # A run's workers (jobs - 1: this process is one) start while this process imports the run's
    # modules and warms up; not for --resume, which may find the run complete (workers started
    # for nothing slow its answer).
    if args.jobs > 1 and args.backend == "loky" and not (args.dry_run or args.resume):
        from tolerance.campaign.workers import start_pool

        start_pool(args.jobs - 1, "tolerance.campaign.runner")
    out = Path(args.out) if args.out else campaign.default_out()
    args.resume_hint = " ".join(
        ["tolerance run", str(args.config), "--out", str(out), "--resume"]
        + [f"--{name} {getattr(args, name)}" for name in ("samples", "seed") if getattr(args, name) is not None]
        + [f"--set '{text}'" for text in args.set or []]
        + (["--keep-chunks"] if args.keep_chunks else [])
    )
    how = {"jobs": args.jobs, "resume": args.resume, "backend": args.backend, "scheduler": args.scheduler}
    if args.dry_run:
        from tolerance.campaign.plan import plan_lines

        plan = campaign.plan(out, **how)
        emit(args, plan, plan_lines(plan))
        return 0
    import tolerance.campaign.runner  # noqa: F401 - the run's modules: their import is start-up, apart from the run's total

    startup_s = started_s()
    run = campaign.run(out, keep_chunks=args.keep_chunks, progress=None, **how)
    emit(args, {"run_dir": str(out), **run.manifest, "startup_s": startup_s}, printing.run_lines(run.manifest, out, startup_s))
    return 0


def process_age_s() -> float | None:
    """Seconds since this process began, from /proc; None where there is none."""
    try:
        start_ticks = int(Path("/proc/self/stat").read_text().rpartition(")")[2].split()[19])
        uptime_s = float(Path("/proc/uptime").read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None
    return max(0.0, uptime_s - start_ticks / os.sysconf("SC_CLK_TCK"))


# Python's own start before this module's import takes tens of ms; a process older than this at
# the import ran another program before it became Python (a shell's exec: bash -c's last command).
MAX_INTERPRETER_START_S = 1.0
_IMPORTED = (time.perf_counter(), process_age_s())


def started_s() -> float:
    """Seconds this process took to get here (the interpreter and the imports before a command's
    work): its age when this module was imported, and the time since. In a process that ran
    another program first (its age then beyond MAX_INTERPRETER_START_S), the time since the
    import only: the interpreter's own start, tens of ms, is left out rather than that program's."""
    imported_at, age = _IMPORTED
    before = age if age is not None and age <= MAX_INTERPRETER_START_S else 0.0
    return before + time.perf_counter() - imported_at


def cmd_gate(args) -> int:
    from tolerance.gate import check_junit, junit_error, junit_xml

    junit = check_junit(Path(args.junit)) if args.junit else None
    try:
        verdict = api.verdict(args.run_dir, args.max_probability, args.confidence, args.fidelity, args.max_disagreement)
    except SpecError as exc:  # no verdict: CI still gets its report, a test case in error
        if junit is not None:
            junit_error(args.run_dir, str(exc), junit)
        raise
    if junit is not None:
        junit_xml(verdict, junit)
    for warning in verdict.warnings:
        print(warning, file=sys.stderr)
    emit(args, verdict.payload(), [verdict.line])
    return 0 if verdict.passed else 1


def cmd_schema(args) -> int:
    print(json.dumps(api.schema(args.which), indent=None if args.json else 2))
    return 0


def cmd_report(args) -> int:
    result = api.report(args.run_dir, args.out)
    emit(args, result, [f"{result['campaign']}: report -> {result['out']}/index.html"
                        f" ({len(result['files'])} files, {result['timings_s']['total_s']:.1f} s)", f"  {result['verdict']}"])  # fmt: skip
    return 0


def cmd_paper(args) -> int:
    from tolerance.report.paper import make_paper

    reference, mach = (api.vehicle(path, args.set) for path in (args.config, args.mach_config))
    result = make_paper(reference, mach, Path(args.out), quick=args.quick, sixdof=not args.no_sixdof)
    emit(args, result, [f"paper figures -> {result['out']}/index.html ({len(result['figures'])} figures,"
                        f" {result['seconds']:.1f} s)", *(f"  {n}" for n in result["notes"])])  # fmt: skip
    return 0


def cmd_allocate(args) -> int:
    campaign = api.Campaign.from_yaml(args.config, args.set)
    out = Path(args.out) if args.out else campaign.default_out("-allocation")
    result = campaign.allocate(args.target, args.confidence, args.scale, args.model, out, args.jobs)
    emit(args, api.json_ready(result.as_dict()), printing.allocation_lines(result))
    return 0


def cmd_sensitivity(args) -> int:
    campaign = api.Campaign.from_yaml(args.config, args.set)
    result = campaign.sensitivity(args.base_samples, args.model, args.out, args.jobs)
    payload = result.as_dict()
    emit(args, api.json_ready(payload), printing.sensitivity_lines(result, payload))
    return 0


def cmd_design(args) -> int:
    campaign = api.Campaign.from_yaml(args.config, args.set)
    result = api.design(campaign, args.vary, ties=args.tie, points=args.points, samples=args.samples,
                        objective=args.objective, refine=args.refine, jobs=args.jobs, out=args.out,
                        progress=sys.stderr.isatty())  # fmt: skip
    emit(args, api.json_ready(result.as_dict()), printing.design_lines(result.study, result.moved, result.out))
    return 0


COMMANDS = {
    "validate": cmd_validate, "simulate": cmd_simulate, "critical": cmd_critical, "run": cmd_run, "gate": cmd_gate,
    "schema": cmd_schema, "bench": cmd_bench, "report": cmd_report, "paper": cmd_paper, "allocate": cmd_allocate,
    "sensitivity": cmd_sensitivity, "design": cmd_design,
}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    restore = _handle_sigterm()
    shown, said = warnings.showwarning, set()

    def show(message, category, *rest, **kwargs):  # a spec's warning as one line, like its errors, once
        if category.__name__ != "SupportWarning":
            shown(message, category, *rest, **kwargs)
        elif str(message) not in said:  # a campaign built again (a design point, a scaled allocation) is checked
            said.add(str(message))  # again, by then with other modules imported, whose warning filters make Python forget it
            print(f"tolerance {args.command}: warning: {message}", file=sys.stderr)

    warnings.showwarning = show
    try:
        with warnings.catch_warnings():
            # numpy's and scipy's overflow warnings: the tool checks the finiteness of what it uses itself
            warnings.simplefilter("ignore", RuntimeWarning)
            return COMMANDS[args.command](args)
    except SpecError as exc:
        return _fail(args, str(exc))
    except (KeyboardInterrupt, Terminated) as exc:
        _stop_workers()  # before the message: a worker mid-chunk stops now
        what = "interrupted" if isinstance(exc, KeyboardInterrupt) else "terminated (SIGTERM)"
        hint = getattr(args, "resume_hint", None)
        print(f"tolerance {args.command}: {what}" + (f"; finish the run with: {hint}" if hint else ""), file=sys.stderr)
        return EXIT_INTERRUPTED if isinstance(exc, KeyboardInterrupt) else EXIT_TERMINATED
    except BrokenPipeError:  # output piped into `head` and the like: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_USAGE
    except Exception as exc:  # noqa: BLE001 - the one place where any failure becomes a message
        return _fail(args, _explain(exc, getattr(args, "resume_hint", None)))
    finally:
        restore()
        _stop_workers()  # idle by now (a killed worker is one loky would stop at exit, taking its time)


MESSAGE_CHARS = 2000  # an error paragraph longer than this is cut (a document's value may be megabytes)
# Characters a terminal would act on (C0, DEL, C1), which a key, a path or a name may hold.
_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f]")


def one_paragraph(message: str) -> str:
    """message on one line, with its control characters as escapes (\\n, \\x1b), cut to MESSAGE_CHARS."""
    text = _CONTROL.sub(lambda m: {"\n": "\\n", "\r": "\\r", "\t": " "}.get(m.group(), f"\\x{ord(m.group()):02x}"), message)
    return text if len(text) <= MESSAGE_CHARS else f"{text[:MESSAGE_CHARS]} ... (cut: {len(text):,} characters in all)"


def _fail(args: argparse.Namespace, message: str) -> int:
    """The error's paragraph on stderr; with --json also one JSON object on stdout, so that a
    script reading stdout gets an answer whatever happened."""
    paragraph = one_paragraph(message)
    print(f"tolerance {args.command}: error: {paragraph}", file=sys.stderr)
    if getattr(args, "json", False):
        print(json.dumps({"error": paragraph, "command": args.command, "exit_code": EXIT_USAGE}))
    return EXIT_USAGE


def _explain(exc: Exception, resume_hint: str | None) -> str:
    """One paragraph for an expected failure (disk, memory, a worker killed, a lost Dask cluster),
    or for a bug."""
    from concurrent.futures import BrokenExecutor

    then = f"; then finish the run with: {resume_hint}" if resume_hint else ""
    where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
    if isinstance(exc, OSError) and exc.errno == errno.ENOSPC:
        return f"the disk is full{where}: free some space (or choose another --out){then}"
    if isinstance(exc, MemoryError):
        return f"out of memory ({exc or 'an allocation failed'}): use fewer --jobs, a smaller chunk_size or fewer samples{then}"
    if isinstance(exc, BrokenExecutor):  # loky's TerminatedWorkerError: a worker killed by a signal (the OOM killer's)
        codes = re.search(r"exit codes of the workers are (\{[^}]*\})", str(exc))
        return (f"a worker process was killed before its work was done{f' (exit codes {codes[1]})' if codes else ''}: the system "
                f"kills a process that runs out of memory, so use fewer --jobs or a smaller chunk_size{then}")  # fmt: skip
    if type(exc).__module__.split(".")[0] == "distributed" or (isinstance(exc, TimeoutError) and "distributed" in sys.modules):
        return (f"the Dask cluster failed ({type(exc).__name__}: {' '.join(str(exc).split())}): check that the scheduler is up and has "
                f"workers (`dask worker ADDRESS`){then}")  # fmt: skip
    if isinstance(exc, OSError):
        return f"{exc.strerror or exc}{where}{then}"
    if os.environ.get(DEBUG_VARIABLE):
        traceback.print_exc()
    return (f"internal error ({type(exc).__name__}: {exc}); this is a bug in tolerance: please report it with the "
            f"command line (set {DEBUG_VARIABLE}=1 to see where it happened){then}")  # fmt: skip


def _handle_sigterm():
    """SIGTERM raises Terminated in the main thread for the command's duration; returns the
    function that restores the previous handler."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None

    def terminate(signum, frame):
        raise Terminated

    previous = signal.signal(signal.SIGTERM, terminate)
    return lambda: signal.signal(signal.SIGTERM, previous)


def _stop_workers() -> None:
    if "joblib" not in sys.modules:  # no pool, and a command that needs none is not slowed by joblib's import
        return
    from tolerance.campaign.workers import shutdown_workers

    shutdown_workers()


def entry() -> int:
    """The console script `tolerance` (and `python -m tolerance.cli`): main(), then an exit
    without the interpreter's last garbage collections, which walk every object numba, scipy
    and pandas made (about 0.3 s) to free memory the process is about to return. gc.freeze
    here, not in main(): in a process that goes on (the tests, a notebook) it would keep
    garbage for good."""
    code = main()
    gc.freeze()
    return code


if __name__ == "__main__":
    sys.exit(entry())
