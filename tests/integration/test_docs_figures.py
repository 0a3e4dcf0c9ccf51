"""Docs that stay true. Every number README.md and docs/*.md quote is tied to a figure recorded in
docs/figures.json by `python scripts/docs_figures.py` (which runs the real commands) and agrees
with it as printed; console blocks and generated tables match the recorded output by format; a
number tied to nothing fails. The quick figures are rerun here, to show the record is current.

When a test here fails after a change of the physics or of an output:
    python scripts/docs_figures.py                  # re-record and reprint every figure (not the
    python scripts/docs_figures.py --only expensive # expensive ones, nor the timings: these two)
    python scripts/docs_figures.py --only speed     # on a quiet machine
"""

from __future__ import annotations

import re
import shutil
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

from figures import quotes  # noqa: E402
from figures.figure import DERIVED, QUICK  # noqa: E402
from figures.numbers import parse, render  # noqa: E402
from figures.registry import BY_ID, FIGURES  # noqa: E402
from figures.runner import Run, scratch  # noqa: E402

RECORD = quotes.load_record()
HINT = f"\n(re-record: {quotes.REFRESH} [--only ID ...]; tie a new number with <!--#ID.KEY--> after it)"


def copy_docs(tmp_path: Path) -> Path:
    (tmp_path / "docs").mkdir()
    for path in quotes.doc_files():
        shutil.copy(path, tmp_path / path.relative_to(ROOT))
    shutil.copy(ROOT / "docs" / "figures.json", tmp_path / "docs" / "figures.json")
    return tmp_path


def test_every_figure_the_docs_quote_agrees_with_its_record():
    errors = quotes.check()
    assert not errors, "\n".join(errors[:40]) + (f"\n... and {len(errors) - 40} more" if len(errors) > 40 else "") + HINT


def test_every_recorded_figure_has_its_command_its_model_and_its_machine():
    assert set(RECORD["figures"]) <= set(BY_ID), "figures recorded that no longer exist: re-record" + HINT
    for name, entry in RECORD["figures"].items():
        assert entry["model"], name
        assert entry["commands"] or DERIVED in entry["groups"], name
        assert entry["machine"]["cpu"] and entry["machine"]["instruction_set"], name
        assert entry["values"] or "quoted" in entry, name


def test_the_speed_table_names_the_machine_of_its_figures():
    """The one speed table says the CPU and instruction set that every timing it quotes ran on."""
    speed = re.search(r"^## Speed\n(.*?)(?=^## )", (ROOT / "README.md").read_text(), flags=re.S | re.M).group(1)
    timing = lambda quote: RECORD["figures"].get(quote.figure, {}).get("timing", False)  # noqa: E731 (False: not recorded yet)
    timed = {q.figure for q in quotes.scan(ROOT / "README.md")[0] if timing(q)}
    assert timed
    for name in timed:
        machine = RECORD["figures"][name]["machine"]
        assert machine["cpu"] in speed and machine["instruction_set"] in speed, (name, machine)
    for path in quotes.doc_files():  # timings are quoted in that table only
        for quote in quotes.scan(path)[0]:
            assert not timing(quote) or path.name == "README.md", (path.name, quote)


@pytest.mark.parametrize("name", [f.id for f in FIGURES if QUICK in f.groups])
def test_the_quick_figures_are_what_their_commands_print_now(name):
    """Rerun the cheap figures: the record is current for what can be rerun quickly."""
    figure = BY_ID[name]
    holder = scratch()
    try:
        entry = figure.run(Run(Path(holder.name)), RECORD)
    finally:
        holder.cleanup()
    recorded = RECORD["figures"][name]
    for key, value in recorded["values"].items():
        assert entry["values"][key] == pytest.approx(value, rel=recorded["tolerance"], abs=1e-300), \
            f"{name}.{key}: {entry['values'][key]!r} now, {value!r} recorded" + HINT  # fmt: skip
    if "quoted" in recorded:
        region = quotes.Region("(rerun)", 1, name, entry["quoted"], 0, 0)
        assert not quotes.region_errors(region, recorded), quotes.region_errors(region, recorded)


def new_errors(tmp_path: Path, name: str, change) -> list[str]:
    """The errors that changing one doc of a copy of the docs adds."""
    root = copy_docs(tmp_path)
    before = set(quotes.check(root))
    doc = root / name
    doc.write_text(change(doc.read_text()))
    return [e for e in quotes.check(root) if e not in before]


def test_a_number_that_drifts_from_its_record_fails_and_a_rewrite_restores_it(tmp_path):
    drift = lambda text: re.sub(r"\d[\d,]*(?=<!--#baseline\.n_lockin-->)", "416", text, count=1)  # noqa: E731
    (error,) = new_errors(tmp_path, "README.md", drift)
    assert "416<!--#baseline.n_lockin-->: the record has" in error
    assert "README.md" in quotes.rewrite(tmp_path)
    assert "416<!--#baseline.n_lockin-->" not in (tmp_path / "README.md").read_text()


def test_a_new_number_tied_to_nothing_fails(tmp_path):
    (error,) = new_errors(tmp_path, "docs/multifidelity.md", lambda t: t + "\nThe screen now runs 12.5 times faster.\n")
    assert "12.5 (after" in error and "tied to no figure" in error


def test_a_console_block_must_be_a_recorded_figure(tmp_path):
    block = "\n```console\n$ tolerance critical configs/reference-1969.yaml\n```\n"
    (error,) = new_errors(tmp_path, "docs/linear-model.md", lambda t: t + block)
    assert "console block that is no figure" in error


def test_a_console_figure_that_changes_its_words_fails(tmp_path):
    cut = lambda t: t.replace("closed-form criterion (coefficients at max q)", "closed-form criterion", 1)  # noqa: E731
    (error,) = new_errors(tmp_path, "README.md", cut)
    assert "figure critical-console, line 3" in error


def test_exempt_text_needs_a_stated_reason(tmp_path):
    exempt = lambda t: t + "\n<!--exempt convenient-->\nIt takes 4.2 s.\n<!--/exempt-->\n"  # noqa: E731
    (error,) = new_errors(tmp_path, "docs/physics.md", exempt)
    assert "exempt reason 'convenient'" in error


def test_one_number_is_exempt_only_with_a_stated_reason(tmp_path):
    (error,) = new_errors(tmp_path, "docs/physics.md", lambda t: t + "\nIt took 4.2<!--history--> s, then 5.3<!--convenient--> s.\n")
    assert "5.3 (after" in error and "tied to no figure" in error


def test_a_marker_inside_an_exempt_region_is_still_checked(tmp_path):
    region = "\n<!--exempt equation-->\nT = 3.44 σ; 99,999<!--#config-baseline.samples--> vehicles.\n<!--/exempt-->\n"
    (error,) = new_errors(tmp_path, "docs/physics.md", lambda t: t + region)
    assert "99,999<!--#config-baseline.samples-->: the record has 100000" in error


@given(st.floats(min_value=1e-12, max_value=1e9), st.sampled_from(["0.00415", "100,000", "3.3·10⁻⁵", "2.600115e-04",
       "−5.200e-4", "0.415 %", "+5.0 %", "1,961", "3.5", "0"]))  # fmt: skip
def test_a_value_printed_in_a_style_reads_back_as_that_value(value, like):
    printed = render(like, value)
    assert parse(printed).agrees(value), (like, value, printed)
