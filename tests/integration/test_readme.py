"""The README is what a new user follows: its commands must parse and work, its CI recipe must
build the report when the gate fails, it must cite only files of the repository, and its
"From a drawing to a campaign" example must say what the shipped campaigns do."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import numpy as np
import pytest
import yaml

from tolerance.campaign.sampling import sample_columns
from tolerance.campaign.tables import clopper_pearson, required_samples
from tolerance.cli import build_parser, main
from tolerance.models.campaigns import load_campaign

REPO = Path(__file__).resolve().parents[2]
README = (REPO / "README.md").read_text()
PARSER = build_parser()
# (language, body) of every fenced block
BLOCKS = re.findall(r"^```(\w*)\n(.*?)^```", README, flags=re.S | re.M)


def section(title: str) -> str:
    """The README's text under the `## title` heading, up to the next `## ` heading."""
    match = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", README, flags=re.S | re.M)
    assert match, f"no section {title!r}"
    return match.group(1)


def commands(text: str) -> list[list[str]]:
    """The `tolerance ...` commands of a shell line (split at && and |, redirections cut)."""
    out = []
    for part in re.split(r"&&|\|\||\||;", text):
        words = shlex.split(part.split(">")[0])
        if words and words[0] == "tolerance":
            out.append(words[1:])
    return out


def parses(argv: list[str]) -> None:
    try:
        PARSER.parse_args(argv)
    except SystemExit as exc:  # argparse's error exit
        pytest.fail(f"`tolerance {' '.join(argv)}` does not parse (exit {exc.code})")


def documented() -> set[str]:
    """The subcommands of the README's command table."""
    return set(re.findall(r"^\| `tolerance (\w+)", section("Commands"), flags=re.M))


# --------------------------------------------------------------------------- set-up


def setup_lines() -> list[str]:
    block = re.search(r"```bash\n(.*?)```", section("Set-up (fresh machine)"), flags=re.S).group(1)
    return [line for line in block.splitlines() if line.strip()]


def ci_commands() -> list[str]:
    lines = (REPO / ".ci" / "run").read_text().splitlines()
    return [line.strip() for line in lines if line.strip() and not line.lstrip().startswith("#")]


def extras(command: str) -> set[str]:
    match = re.search(r"\.\[([\w,]+)\]", command)
    return set(match.group(1).split(",")) if match else set()


def test_the_setup_is_two_commands_and_the_second_is_what_ci_runs():
    install_and_run, test = setup_lines()
    assert ci_commands()[-1] == test == "python -m pytest -q"


def test_ci_installs_what_the_readme_installs_and_the_readme_says_what_more():
    install = setup_lines()[0].split("&&")[0].strip()
    ci_install = next(c for c in ci_commands() if "pip install" in c)
    assert install.startswith("pip install -e ") and " -e " in ci_install
    assert extras(install) <= extras(ci_install)
    for extra in extras(ci_install) - extras(install):
        assert f"`{extra}`" in section("Set-up (fresh machine)")


def test_the_first_command_runs_a_shipped_campaign():
    (argv,) = commands(setup_lines()[0])
    parses(argv)
    assert argv[0] == "run" and (REPO / argv[1]).is_file()


# --------------------------------------------------------------------------- the CI recipe


def recipe() -> dict:
    (body,) = [body for lang, body in BLOCKS if lang == "yaml" and "jobs:" in body]
    return yaml.safe_load(body)


def steps() -> list[dict]:
    (job,) = recipe()["jobs"].values()
    return job["steps"]


def test_every_run_step_is_a_documented_command_that_parses():
    runs = [step["run"] for step in steps() if "run" in step]
    assert runs
    for line in runs:
        if line.startswith("pip install"):
            assert line.startswith("pip install -e "), line  # as the set-up installs it
            continue
        (argv,) = commands(line)
        parses(argv)
        assert argv[0] in documented()
        if argv[0] == "run":
            assert (REPO / argv[1]).is_file()


def test_the_recipe_uses_a_python_the_package_accepts():
    (setup,) = [s for s in steps() if s.get("uses", "").startswith("actions/setup-python")]
    version = tuple(int(x) for x in str(setup["with"]["python-version"]).split("."))
    required = re.search(r'requires-python = ">=(\d+)\.(\d+)"', (REPO / "pyproject.toml").read_text()).groups()
    assert version >= tuple(int(x) for x in required)


def _runs(step: dict, failed: bool, outcomes: dict[str, str]) -> bool:
    """Whether GitHub Actions runs `step`: no `if` means success(); the expressions used here
    (always(), success(), failure(), steps.<id>.outcome == '...', &&, ||) evaluated as it does."""
    condition = str(step.get("if", "success()"))
    condition = re.sub(r"steps\.([\w-]+)\.outcome", lambda m: repr(outcomes.get(m.group(1), "skipped")), condition)
    condition = condition.replace("&&", " and ").replace("||", " or ")
    names = {"always": lambda: True, "success": lambda: not failed, "failure": lambda: failed}
    return bool(eval(condition, {"__builtins__": {}}, names))  # noqa: S307 -- the README's own text


def simulate(failing: str | None) -> list[str]:
    """The steps that run when the step whose command starts with `failing` exits non-zero."""
    ran, failed, outcomes = [], False, {}
    for step in steps():
        name = step.get("run", step.get("uses", ""))
        if not _runs(step, failed, outcomes):
            outcomes[step.get("id", name)] = "skipped"
            continue
        ran.append(name)
        bad = failing is not None and name.startswith(failing)
        failed |= bad
        outcomes[step.get("id", name)] = "failure" if bad else "success"
    return ran


def test_the_report_and_the_upload_run_when_the_gate_fails():
    ran = simulate(failing="tolerance gate")
    assert any(r.startswith("tolerance report") for r in ran)
    assert any(r.startswith("actions/upload-artifact") for r in ran)


def test_every_step_runs_when_all_pass_and_the_upload_runs_whatever_fails():
    assert len(simulate(failing=None)) == len(steps())
    for failing in ("tolerance run", "pip install"):
        ran = simulate(failing)
        assert not any(r.startswith("tolerance report") for r in ran)  # nothing to report on
        assert ran[-1].startswith("actions/upload-artifact")


def test_the_upload_holds_what_the_steps_write():
    (upload,) = [s for s in steps() if s.get("uses", "").startswith("actions/upload-artifact")]
    paths = set(upload["with"]["path"].split())
    written = set()
    for step in steps():
        for argv in commands(step.get("run", "")):
            args = PARSER.parse_args(argv)
            if argv[0] == "report":
                written.add(args.out or f"{args.run_dir.as_posix()}/report")
            if argv[0] == "gate" and args.junit:
                written.add(args.junit)
    assert paths == written


# --------------------------------------------------------------------------- every command


def test_every_command_in_a_code_block_parses():
    found = []
    for lang, body in BLOCKS:
        if lang == "bash":
            found += [argv for line in body.splitlines() for argv in commands(line)]
        elif lang == "console":
            found += [argv for line in body.splitlines() if line.startswith("$ ") for argv in commands(line[2:])]
    assert len(found) >= 8
    for argv in found:
        parses(argv)


def test_every_option_of_the_command_table_exists():
    rows = re.findall(r"^\| `tolerance (\w+)([^`]*)`", section("Commands"), flags=re.M)
    assert {name for name, _ in rows} == set(PARSER._subparsers._group_actions[0].choices)
    for name, usage in rows:
        options = PARSER._subparsers._group_actions[0].choices[name]._option_string_actions
        for option in re.findall(r"--[\w-]+", usage):
            assert option in options, f"tolerance {name} has no {option}"


# --------------------------------------------------------------------------- citations


def test_the_readme_cites_only_files_of_the_repository():
    assert "shared/" not in README
    links = re.findall(r"\]\(([^)\s]+)\)", README)
    paths = re.findall(r"`((?:configs|docs|tests|scripts|reports|tolerance|\.ci)/[\w./-]*)`", README)
    assert links and paths
    for path in [*links, *paths]:
        if not path.startswith("http"):
            assert (REPO / path).exists(), path


def test_every_readme_section_the_repository_names_exists():
    """Code, configs and docs say (README, 'Some heading'): each must be a heading or a bold lead-in."""
    files = [*REPO.glob("tolerance/**/*.py"), *REPO.glob("configs/*.yaml"), *REPO.glob("docs/*.md")]
    # (README, 'X'), also split over two string literals: (README, "\n  f"'X'
    cited = {m for f in files for m in re.findall(r"README,\s*(?:\"\s*f?\")?['\"]([^'\"\n]+)['\"]", f.read_text())}
    assert "From a drawing to a campaign" in cited
    for title in cited:
        assert re.search(rf"^#+ {re.escape(title)}$|\*\*{re.escape(title)}\.?\*\*", README, flags=re.M), title


def test_the_docs_cite_nothing_outside_the_repository():
    for doc in (REPO / "docs").glob("*.md"):
        text = doc.read_text()
        assert "shared/" not in text
        for link in re.findall(r"\]\(([^)\s]+)\)", text):
            assert link.startswith("http") or (doc.parent / link).exists(), (doc.name, link)


def test_the_zero_failure_rule_of_the_docs():
    text = (REPO / "docs" / "physics.md").read_text()
    assert f"{required_samples(1e-3, 0.95):,} runs for P = 10⁻³" in text
    assert f"{required_samples(0.0027, 0.95):,} for P = 0.27 %" in text


# --------------------------------------------------------------------------- the drawing example


DRAWING = {"parameters": REPO / "configs" / "drawing-as-parameters.yaml", "limits": REPO / "configs" / "drawing-as-limits.yaml"}
OFFSET_T, MOMENT_X = 0.002, 1e-4  # the drawing: c.g. offset within 0.002 ft, trim moments +-1e-4


def readme_row(path: Path) -> list[str]:
    (row,) = [line for line in section("From a drawing to a campaign").splitlines() if f"`configs/{path.name}`" in line]
    return [cell.strip() for cell in row.strip("|").split("|")]


def test_the_two_readings_differ_only_by_the_stated_conversions():
    (loose, _), (tight, _) = (load_campaign(DRAWING[k]) for k in ("parameters", "limits"))
    assert loose.tolerances["asymmetry.cg_offset"].radius.scale == OFFSET_T
    assert tight.tolerances["asymmetry.cg_offset"].radius.scale == pytest.approx(OFFSET_T / 3.44, rel=1e-3)
    for key in ("asymmetry.cn0", "asymmetry.cm0"):
        assert loose.tolerances[key].std == MOMENT_X
        assert tight.tolerances[key].std == pytest.approx(MOMENT_X / 3, rel=1e-3)
    same = {"tolerances", "name"}
    assert loose.model_dump(exclude=same) == tight.model_dump(exclude=same)
    assert loose.tolerances["entry.roll_rate_rad_s"] == tight.tolerances["entry.roll_rate_rad_s"]


@pytest.mark.parametrize("reading", DRAWING)
def test_the_share_of_parts_outside_the_drawing_is_as_stated(reading):
    """Sample each campaign and count the vehicles outside the drawing's limits; the README's
    percentages must lie within the 99.9 % two-sided bounds of the count."""
    spec, _ = load_campaign(DRAWING[reading])
    columns = sample_columns(spec, 0, spec.samples)
    outside = {
        "offset": np.count_nonzero(columns["asymmetry.cg_offset.radius"] > OFFSET_T),
        "moment": np.count_nonzero(np.abs(columns["asymmetry.cn0"]) > MOMENT_X),
    }
    stated = re.findall(r"([\d.]+) %", readme_row(DRAWING[reading])[3])
    assert len(stated) == len(outside)
    for (name, k), text in zip(outside.items(), stated):
        share = float(text) / 100
        half_unit = 0.5 * 10.0 ** -len(text.partition(".")[2]) / 100  # the README rounds to what it prints
        low, high = clopper_pearson(k, spec.samples, 0.999, two_sided=True)
        assert low - half_unit <= share <= high + half_unit, (name, k, text)


def test_the_verdicts_of_the_readme_on_a_small_run(tmp_path, capsys):
    """4,096 vehicles are enough for both verdicts: as parameters P ~ 1 % fails the 1e-3 gate;
    as limits, no lock-in in 4,096 gives an upper 95 % bound of 7.3e-4, a pass."""
    for reading, path in DRAWING.items():
        out = tmp_path / reading
        assert main(["run", str(path), "--samples", "4096", "--set", "models.truth=null", "--out", str(out)]) == 0
        verdict = readme_row(path)[-1]
        assert main(["gate", str(out)]) == {"PASS": 0, "FAIL": 1}[verdict]
        assert capsys.readouterr().out.strip().splitlines()[-1].startswith(f"{verdict} drawing-as-{reading}")
