"""Start-up: the commands that compute nothing (`--help`, `validate`, `schema`) import none of
the heavy modules (numba and its LLVM, scipy.stats, matplotlib, pandas, pyarrow), and the ones
that do load them only when they get to work. Behaviour, not a timing: each in a fresh process."""

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from tolerance.models import registry
from tolerance.specs import external

REPO = Path(__file__).resolve().parents[2]
HEAVY = ("numba", "llvmlite", "scipy.stats", "matplotlib", "pandas", "pyarrow")
PROBE = f"""
import json, sys
from tolerance.cli import main
try:
    code = main(sys.argv[1:])
except SystemExit as exc:  # argparse's --help
    code = exc.code
print(json.dumps({{"code": code, "loaded": [m for m in {HEAVY!r} if m in sys.modules]}}))
"""


def loaded(*argv: str) -> dict:
    out = subprocess.run([sys.executable, "-c", PROBE, *argv], cwd=REPO, capture_output=True, text=True, check=True).stdout
    return json.loads(out.splitlines()[-1])


@pytest.mark.parametrize("argv", [
    ["--help"], ["run", "--help"], ["gate", "--help"], ["schema"],
    ["validate", "configs/baseline-tolerances.yaml"], ["validate", "configs/reference-1969.yaml"],
    ["validate", "configs/tight-tolerances.yaml", "--set", "samples=8192"],
])  # fmt: skip
def test_commands_that_compute_nothing_import_nothing_heavy(argv):
    assert loaded(*argv) == {"code": 0, "loaded": []}


def test_a_command_that_computes_loads_them_with_numbas_full_width():
    """`simulate` imports numba, and tolerance.simd has set its target features just before."""
    probe = PROBE.replace("print(", "import os; print(os.environ.get('NUMBA_CPU_FEATURES', ''), file=sys.stderr); print(")
    done = subprocess.run([sys.executable, "-c", probe, "simulate", "configs/reference-1969.yaml"], cwd=REPO,
                          capture_output=True, text=True, check=True)  # fmt: skip
    assert {"numba", "pandas"} <= set(json.loads(done.stdout.splitlines()[-1])["loaded"])
    assert done.stderr.strip() != ""  # a host whose features LLVM cannot tell would leave it unset: not this one


def test_the_registry_names_the_external_model_as_its_spec_does():
    assert registry.EXTERNAL_MODEL == external.EXTERNAL_MODEL


def test_the_start_up_a_run_prints_counts_the_interpreter_and_not_a_program_before_it():
    """started_s, which `run` prints beside its total: the seconds since the process began (0.5 s
    of sleep before the import are in it), but not the seconds a shell spent in the same process
    before it exec'd Python (`bash -c '...; tolerance run'` runs its last command so): /proc's
    age of the process counts those, 1.5 s here."""
    code = ("import time; time.sleep(0.5); from tolerance.cli import process_age_s, started_s; time.sleep(0.2); "
            "print(process_age_s(), started_s())")  # fmt: skip
    direct = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    after_exec = subprocess.run(["bash", "-c", f"sleep 1.5; exec {shlex.quote(sys.executable)} -c {shlex.quote(code)}"],
                                capture_output=True, text=True, check=True).stdout.split()  # fmt: skip
    age, started = map(float, direct)
    assert 0.7 <= started <= age + 0.01 and age < 120
    age, started = map(float, after_exec)
    assert age >= 1.5 + 0.2 and 0.2 <= started < 1.0


def test_the_start_up_a_run_prints_counts_the_import_of_the_runs_modules(tmp_path):
    """The run's total begins once its modules are imported (tolerance.campaign.runner, about a
    second), so the start-up it prints must count their import, or a second is in neither."""
    code = ("import sys; import tolerance.cli as cli; started = cli.started_s; "
            "cli.started_s = lambda: print('runner imported:', 'tolerance.campaign.runner' in sys.modules) or started(); "
            f"sys.exit(cli.main(['run', {str(REPO / 'configs' / 'baseline-tolerances.yaml')!r}, '--out', {str(tmp_path / 'run')!r}, "
            "'--samples', '4096', '--set', 'models.truth=null']))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "runner imported: True" in out, out


def test_run_prints_its_start_up_beside_its_total(tmp_path, capsys):
    from tolerance.cli import main
    from tolerance.specs.campaign import SEED_BLOCK

    argv = ["run", str(REPO / "configs" / "baseline-tolerances.yaml"), "--out", str(tmp_path / "run"), "--samples",
            str(SEED_BLOCK), "--set", "models.truth=null"]  # fmt: skip
    assert main(argv) == 0
    total = next(line for line in capsys.readouterr().out.splitlines() if "sampling+physics" in line)
    assert re.search(r" s of start-up before it: Python and the imports\): (kernels loaded|\d+ kernels compiled) ", total)
