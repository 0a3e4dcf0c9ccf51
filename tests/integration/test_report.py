"""`tolerance report` and `tolerance paper`: the files, the page's links, refusals of bad
input with nothing written, legibility (class colours apart also to colour-blind readers, text
sizes, words and units on the axes, one percent format, no empty section), and the page in a
real headless browser (Debian's chromium and chromedriver, driven by selenium; skipped only
when chromium is not installed)."""

from __future__ import annotations

import json
import re
import shutil
import sys
import tempfile
from html import unescape
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import pandas as pd
import pytest
from matplotlib import image
from PIL import Image

from tolerance.campaign import store
from tolerance.campaign.runner import run_campaign
from tolerance.cli import main
from tolerance.gate import evaluate
from tolerance.models import get_model
from tolerance.physics.criteria import modified_trim_angle, modified_trim_orientation
from tolerance.report import figures
from tolerance.physics.classify import CLASSES
from tolerance.report.paper_cases import CM0, CN0, trim_grid
from tolerance.report.publish import png_bytes
from tolerance.report.style import CLASS_COLORS, label, new_figure, pct, pct_range, quantity, significant, smallest_text_pt
from tolerance.models.campaigns import load_campaign
from tolerance.specs.campaign import SEED_BLOCK

from .colour import VISIONS, ciede2000, closest_pair, difference, hex_rgb, lab

CAMPAIGN = Path(__file__).resolve().parents[2] / "configs" / "baseline-tolerances.yaml"
CHROMIUM, CHROMEDRIVER = Path("/usr/bin/chromium"), Path("/usr/bin/chromedriver")
TRUTH_SAMPLES = 80  # 5 strata: one per class the screen finds in 8,192 vehicles
SMALLEST_TEXT_PX = 10  # as displayed at the browser's default width below
WINDOW = (1280, 900)
# CIEDE2000: > ~20 tells categories apart at a glance; ~10 still under simulated dichromacy
CLASS_DIFFERENCE = {None: 20.0, "protanopia": 10.0, "deuteranopia": 10.0, "tritanopia": 10.0}
LOCKIN_BREAKOUT_DIFFERENCE = 40.0  # the two classes whose points lie side by side
try:
    import tolerance.models.sixdof  # noqa: F401

    HAVE_SIXDOF = True
except Exception:  # the 6-DOF is optional for the report: without it the run makes no truth runs
    HAVE_SIXDOF = False


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """The shipped baseline campaign, cut to 2 seed blocks (with a few 6-DOF truth runs when the 6-DOF imports)."""
    out = tmp_path_factory.mktemp("campaign") / "run"
    overrides = [f"samples={2 * SEED_BLOCK}", f"chunk_size={SEED_BLOCK}", f"models.truth_samples={TRUTH_SAMPLES if HAVE_SIXDOF else 0}"]
    campaign, vehicle = load_campaign(CAMPAIGN, overrides)
    run_campaign(campaign, vehicle, out, progress=False)
    return out


@pytest.fixture(scope="module")
def report(run_dir) -> tuple[Path, dict]:
    assert main(["report", str(run_dir)]) == 0
    folder = run_dir / "report"
    return folder, json.loads((folder / "report.json").read_text())


@pytest.fixture(scope="module")
def bare_report(tmp_path_factory) -> tuple[Path, dict]:
    """A campaign with no tables and no 6-DOF check, one seed block: its report has no section for either."""
    out = tmp_path_factory.mktemp("bare") / "run"
    campaign, vehicle = load_campaign(CAMPAIGN, [f"samples={SEED_BLOCK}", f"chunk_size={SEED_BLOCK}", "models.truth=null", "tables=[]"])
    run_campaign(campaign, vehicle, out, progress=False)
    assert main(["report", str(out)]) == 0
    return out / "report", json.loads((out / "report" / "report.json").read_text())


@pytest.fixture(scope="module")
def coarse_report(tmp_path_factory) -> tuple[Path, dict]:
    """One seed block and 12 truth runs: too few runs for a stratum per class, so the strata are
    cut by the margin alone (here one stratum of every class)."""
    out = tmp_path_factory.mktemp("coarse") / "run"
    campaign, vehicle = load_campaign(CAMPAIGN, [f"samples={SEED_BLOCK}", f"chunk_size={SEED_BLOCK}", "models.truth_samples=12"])
    run_campaign(campaign, vehicle, out, progress=False)
    assert main(["report", str(out)]) == 0
    return out / "report", json.loads((out / "report" / "report.json").read_text())


class Links(HTMLParser):
    """Every src/href of a page, and whether it has scripts."""

    def __init__(self):
        super().__init__()
        self.links, self.images, self.scripts = [], [], 0

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.scripts += tag == "script"
        for key in ("src", "href"):
            if attrs.get(key) is not None:
                self.links.append(attrs[key])
        if tag == "img":
            self.images.append(attrs["src"])


def parse(html: str) -> Links:
    links = Links()
    links.feed(html)
    return links


def not_blank(path: Path) -> float:
    pixels = image.imread(path)
    assert pixels.size > 0
    return float(pixels[..., :3].std())


def test_report_files_and_figures(report):
    folder, record = report
    expected = {"index.html", "histories.png", "asymmetry.png", "table-asymmetry-cn0.png", "table-asymmetry-cn0-x-asymmetry-cm0.png",
                "trim-delta-p.png", "trim-load-factor.png", "distributions.png"} | ({"strata.png", "truth.png"} if HAVE_SIXDOF else set())  # fmt: skip
    assert set(record["files"]) == expected
    assert {p.name for p in folder.iterdir()} == expected | {"report.json"}
    for name in expected - {"index.html"}:
        assert (folder / name).stat().st_size > 1000, name
        assert not_blank(folder / name) > 0.01, f"{name} is blank"


def test_page_references_only_local_files(report):
    folder, _ = report
    html = (folder / "index.html").read_text()
    style = html.split("<style>")[1].split("</style>")[0]
    assert "&#" not in style and "&quot;" not in style and "&gt;" not in style  # inline CSS is not HTML-escaped
    links = parse(html)
    assert links.scripts == 0
    for link in links.links:
        if link.startswith("#") or link == "data:,":  # in-page anchors; the empty favicon (no request)
            continue
        parts = urlparse(link)
        assert not parts.scheme and not parts.netloc and not link.startswith("/"), f"non-local reference {link!r}"
        assert (folder / link).is_file(), f"{link} is referenced but missing"
    assert sorted(links.images) == sorted(p.name for p in folder.glob("*.png"))


def test_summary_holds_the_run_numbers(report, run_dir):
    folder, record = report
    html = unescape((folder / "index.html").read_text())
    manifest = json.loads((run_dir / "manifest.json").read_text())
    verdict = evaluate(run_dir)
    assert verdict.line in html and record["verdict"] == verdict.line
    assert manifest["config_hash"] in html and f"{2 * SEED_BLOCK:,}" in html
    lock = manifest["lockin"]
    for value in (lock["p_lockin"], lock["ci_low"], lock["ci_high"]):
        assert pct(value) in html
    assert "max lateral load factor > 10 g" in html
    assert ("no truth runs" in html) != HAVE_SIXDOF
    for key in load_campaign(CAMPAIGN, [])[0].tolerances:  # the tolerance table: dotted path, then words
        assert f"<code>{key}</code>" in html
    assert "trim yawing-moment coefficient C<sub>n0</sub>" in html and "c.g. offset radius" in html


def test_representatives_refly_to_their_stored_outcome(report):
    _, record = report
    reps = record["representatives"]
    assert len({r["stored_class"] for r in reps}) >= 3  # the baseline campaign has several classes
    for r in reps:
        assert r["reflown_class"] == r["stored_class"], r
        assert r["reflown_delta_p_rad_s"] == pytest.approx(r["stored_delta_p_rad_s"], abs=1e-9), r


def test_report_is_reproducible_and_replaces_itself(report, run_dir, tmp_path):
    folder, _ = report
    other = tmp_path / "again"
    assert main(["report", str(run_dir), "--out", str(other)]) == 0
    assert main(["report", str(run_dir), "--out", str(other)]) == 0  # its own folder: replaced
    for name in ("asymmetry.png", "histories.png", "table-asymmetry-cn0.png", *(["strata.png"] if HAVE_SIXDOF else [])):
        assert (other / name).read_bytes() == (folder / name).read_bytes(), name


def corrupt_copy(run_dir: Path, tmp_path: Path, name: str, change) -> Path:
    copy = tmp_path / name
    shutil.copytree(run_dir, copy, ignore=shutil.ignore_patterns("report", "chunks"))
    change(copy)
    return copy


@pytest.mark.parametrize(
    "case, change, message",
    [
        ("no-manifest", lambda d: (d / "manifest.json").unlink(), "not a tolerance run directory"),
        ("running", lambda d: (d / "manifest.json").write_text((d / "manifest.json").read_text().replace('"complete"', '"running"')),
         "not complete"),
        ("garbled-samples", lambda d: (d / "samples.parquet").write_bytes(b"PAR1 not really"), "samples.parquet"),
        ("no-samples", lambda d: (d / "samples.parquet").unlink(), "incomplete"),
        ("garbled-tables", lambda d: (d / "lockin.parquet").write_bytes(b"\x00" * 64), "lockin.parquet"),
    ],
)  # fmt: skip
def test_bad_run_directory_is_exit_2_with_nothing_written(run_dir, tmp_path, capsys, case, change, message):
    bad = corrupt_copy(run_dir, tmp_path, case, change)
    assert main(["report", str(bad)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (bad / "report").exists()
    assert [p.name for p in bad.iterdir() if p.name.startswith(".") and p.name != store.LOCK] == []  # no staging folder left


def test_refuses_a_foreign_folder_and_a_missing_run(run_dir, tmp_path, capsys):
    assert main(["report", str(tmp_path / "nowhere")]) == 2
    assert "not a directory" in capsys.readouterr().err
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep")
    assert main(["report", str(run_dir), "--out", str(foreign)]) == 2
    assert "not written by tolerance" in capsys.readouterr().err
    assert [p.name for p in foreign.iterdir()] == ["notes.txt"] and (foreign / "notes.txt").read_text() == "keep"


def user_files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() if p.is_file() else b"" for p in sorted(folder.rglob("*"))}


def test_a_foreign_report_json_does_not_make_a_folder_the_tools(run_dir, tmp_path, capsys):
    """A folder with somebody's report.json (the name the tool's marker has) and their files:
    refused, every file left as it was."""
    folder = tmp_path / "D"
    (folder / "photos").mkdir(parents=True)
    (folder / "photos" / "a.jpg").write_bytes(b"\xff\xd8 a photo")
    (folder / "notes.txt").write_text("keep")
    (folder / "report.json").write_text(json.dumps({"tool": "tolerance", "kind": "mine"}))
    before = user_files(folder)
    assert main(["report", str(run_dir), "--out", str(folder)]) == 2
    assert "not written by tolerance" in capsys.readouterr().err and user_files(folder) == before


def test_a_report_folder_is_replaced_only_while_it_holds_only_the_tools_files(run_dir, tmp_path, capsys):
    folder = tmp_path / "D"
    assert main(["report", str(run_dir), "--out", str(folder)]) == 0
    written = json.loads((folder / "report.json").read_text())["tolerance_folder"]
    assert written["tool"] == "tolerance" and set(written["files"]) | {"report.json"} == {p.name for p in folder.iterdir()}
    assert main(["report", str(run_dir), "--out", str(folder)]) == 0  # its own folder: replaced
    (folder / "notes.txt").write_text("keep")  # a user's file put into the report folder
    before = user_files(folder)
    assert main(["report", str(run_dir), "--out", str(folder)]) == 2
    err = capsys.readouterr().err
    assert "did not write there (notes.txt)" in err and user_files(folder) == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no staging or old folder left


def test_json_output(run_dir, tmp_path, capsys):
    assert main(["report", str(run_dir), "--out", str(tmp_path / "r"), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["out"] == str(tmp_path / "r") and payload["timings_s"]["total_s"] > 0
    assert payload["scatter_points"] == 2 * SEED_BLOCK  # fewer samples than the subsample size: all shown


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    """Headless chromium at the default window size, for every page of this module."""
    if not (CHROMIUM.exists() and CHROMEDRIVER.exists()):
        pytest.skip("needs Debian's chromium and chromium-driver (apt-get install -y chromium chromium-driver)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", f"--window-size={WINDOW[0]},{WINDOW[1]}"):  # fmt: skip
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tempfile.mkdtemp(dir=tmp_path_factory.mktemp('chromium'))}")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)
    yield driver
    driver.quit()


# What the page shows, as the browser lays it out: each image's bitmap and displayed width,
# the class swatches' computed colours, what each h2 section holds up to the next h2, the
# headline's cards (text and place) and the text of every cell of the tables with an id.
PAGE_FACTS = """
const sections = Array.from(document.querySelectorAll('h2')).map(h => {
  let held = {id: h.id, images: 0, tables: 0};
  for (let n = h.nextElementSibling; n && n.tagName !== 'H2'; n = n.nextElementSibling) {
    held.images += n.querySelectorAll('img').length + (n.tagName === 'IMG');
    held.tables += n.querySelectorAll('table').length + (n.tagName === 'TABLE');
  }
  return held;
});
return {
  loaded: document.readyState === 'complete' && Array.from(document.images).every(i => i.complete && i.naturalWidth > 0),
  images: Array.from(document.images).map(i => ({src: i.getAttribute('src'), natural: i.naturalWidth, shown: i.clientWidth})),
  swatches: Array.from(document.querySelectorAll('.swatch')).map(s => [s.dataset.class, getComputedStyle(s).backgroundColor]),
  nav: Array.from(document.querySelectorAll('nav a')).map(a => a.getAttribute('href')),
  sections: sections,
  headline: Array.from(document.querySelectorAll('#headline .card')).map(c => ({kind: c.className, text: c.innerText,
                                                                                 rect: c.getBoundingClientRect().toJSON()})),
  tables: Object.fromEntries(Array.from(document.querySelectorAll('table[id]')).map(t =>
    [t.id, Array.from(t.rows).map(r => Array.from(r.cells).map(c => c.innerText.trim()))])),
};
"""


def open_page(driver, folder: Path) -> dict:
    """The page's facts (PAGE_FACTS), after checking it loaded every image with no console error."""
    driver.get((folder / "index.html").resolve().as_uri())
    facts = driver.execute_script(PAGE_FACTS)
    severe = [entry for entry in driver.get_log("browser") if entry["level"] == "SEVERE"]
    assert severe == []
    assert facts["loaded"], facts["images"]
    assert sorted(i["src"] for i in facts["images"]) == sorted(p.name for p in folder.glob("*.png"))
    empty = [s["id"] for s in facts["sections"] if s["images"] + s["tables"] == 0]
    assert empty == [], f"sections without a figure or table: {empty}"
    assert facts["nav"] == [f"#{s['id']}" for s in facts["sections"]]
    return facts


def check_text_sizes(folder: Path, record: dict, facts: dict) -> None:
    for shown in facts["images"]:  # text in px on screen = pt / 72 * the PNG's dpi * displayed / bitmap width
        dpi = Image.open(folder / shown["src"]).info["dpi"][0]
        px = record["smallest_text_pt"][shown["src"]] / 72 * dpi * shown["shown"] / shown["natural"]
        assert px >= SMALLEST_TEXT_PX, f"{shown['src']}: text of {px:.1f} px at {shown['shown']} px wide"


def test_page_in_a_headless_browser(report, browser, tmp_path):
    folder, record = report
    facts = open_page(browser, folder)
    expected = ["summary", *(["strata", "truth"] if HAVE_SIXDOF else []), "histories", "asymmetry", "tables", "trim", "loads"]
    assert [s["id"] for s in facts["sections"]] == expected  # the truth's sections first: the headline stands on them
    check_text_sizes(folder, record, facts)
    swatches = {name: np.array([int(v) for v in rgb[rgb.index("(") + 1 : -1].split(",")[:3]]) / 255 for name, rgb in facts["swatches"]}
    assert list(swatches) == list(CLASSES)
    for name, rgb in swatches.items():
        assert rgb == pytest.approx(hex_rgb(CLASS_COLORS[name]), abs=0.6 / 255), name  # the figures' colours
    for vision, least in CLASS_DIFFERENCE.items():
        closest = closest_pair(swatches, vision)
        assert closest[0] >= least, f"{vision or 'normal vision'}: {closest}"
        assert difference(swatches["persistent_lockin"], swatches["breakout"], vision) >= LOCKIN_BREAKOUT_DIFFERENCE, vision
    shot = tmp_path / "screenshot.png"
    assert browser.save_screenshot(str(shot))
    assert not_blank(shot) > 0.01


def test_no_empty_section_without_tables_or_6dof(bare_report, browser):
    folder, record = bare_report
    facts = open_page(browser, folder)
    assert [s["id"] for s in facts["sections"]] == ["summary", "histories", "asymmetry", "trim", "loads"]
    assert not any(name.startswith("table-") or name in ("truth.png", "strata.png") for name in record["files"])
    lock = json.loads((folder.parent / "manifest.json").read_text())["lockin"]
    (card,) = facts["headline"]  # the screen's probability is the answer, and says so
    assert f"with the {get_model(lock['model']).label}: the screen's (no truth model ran)" in card["text"]
    assert pct(lock["p_lockin"]) in card["text"] and pct_range(lock["ci_low"], lock["ci_high"]) in card["text"]
    assert "strata-table" not in facts["tables"] and len(facts["tables"]["bad-outcomes"][0]) == 4  # screen columns only


@pytest.mark.skipif(not HAVE_SIXDOF, reason="the 6-DOF does not import: the run has no truth runs")
def test_strata_cut_by_the_margin_alone(coarse_report, browser):
    folder, record = coarse_report
    facts = open_page(browser, folder)
    check_text_sizes(folder, record, facts)
    assert "strata.png" in record["files"]
    _, _, strata, *_ = truth_facts(folder.parent)
    assert list(strata["screen_class"]) == ["all"]
    header, row, total = facts["tables"]["strata-table"]
    assert row[:2] == ["0", "all classes"] and row[3:6] == [f"{SEED_BLOCK:,}", "100%", "12"] and total[5] == "12"


def truth_facts(run_dir: Path) -> tuple[dict, dict, pd.DataFrame, pd.Series, pd.Series]:
    """The manifest's truth_lockin and lockin, lockin.parquet's strata rows (in order) and its
    overall rows of the truth and of the screen."""
    manifest = json.loads((run_dir / "manifest.json").read_text())
    truth, screen = manifest["truth_lockin"], manifest["lockin"]
    tables = pd.read_parquet(run_dir / "lockin.parquet")
    rows = tables[tables["model"] == truth["model"]]
    overall = tables[(tables["table"] == "overall")].set_index("model")
    return truth, screen, rows[rows["table"] == "strata"].sort_values("bin"), overall.loc[truth["model"]], overall.loc[screen["model"]]


@pytest.mark.skipif(not HAVE_SIXDOF, reason="the 6-DOF does not import: the run has no truth runs")
def test_headline_is_the_truths_probability_with_the_screens_beside_it(report, run_dir, browser):
    truth, screen, *_ = truth_facts(run_dir)
    facts = open_page(browser, report[0])
    answer, aside = facts["headline"]
    assert "answer" in answer["kind"] and "screen" in aside["kind"]
    model, screened_by = get_model(truth["model"]).label, get_model(screen["model"]).label
    text = answer["text"]
    assert text.startswith(f"P(persistent lock-in) at {model} fidelity")
    assert pct(truth["p_lockin"]) in text and f"bounds {pct_range(truth['ci_low'], truth['ci_high'])}" in text
    assert f"{truth['runs']:,} {model} runs" in text and f"over {truth['n']:,} vehicles screened by the {screened_by}" in text
    assert f"Method {truth['method']}" in text and f"worth {truth['effective_sample_size']:,.0f} plain {model} runs" in text
    assert aside["text"].startswith(f"The screen's P(persistent lock-in), {screened_by}") and "Not the answer" in aside["text"]
    assert pct(screen["p_lockin"]) in aside["text"] and f"bounds {pct_range(screen['ci_low'], screen['ci_high'])}" in aside["text"]
    a, b = answer["rect"], aside["rect"]
    assert abs(a["top"] - b["top"]) < 1 and b["left"] >= a["right"], (a, b)  # side by side, the truth's first


@pytest.mark.skipif(not HAVE_SIXDOF, reason="the 6-DOF does not import: the run has no truth runs")
def test_tables_show_lockin_parquet_at_both_fidelities(report, run_dir, browser):
    truth, screen, strata, truth_row, screen_row = truth_facts(run_dir)
    tables = open_page(browser, report[0])["tables"]

    def cells(row, key, suffix):
        return [f"{int(row[f'n_{key}']):,}", pct(row[f"p_{key}"]), pct_range(row[f"ci_low{suffix}"], row[f"ci_high{suffix}"])]

    events = {"roll-classes": [(label(c), f"class_{c}") for c in CLASSES],
              "bad-outcomes": [("persistent lock-in (gated)", "lockin"), ("max lateral load factor > 10 g", "max_load_factor_g")]}  # fmt: skip
    for table, rows in events.items():
        assert len(tables[table]) == 2 + len(rows)  # two header rows: the truth's columns, then the screen's
        for shown, (name, key) in zip(tables[table][2:], rows):
            suffix = "" if key == "lockin" else f"_{key}"
            assert shown == [name, *cells(truth_row, key, suffix), *cells(screen_row, key, suffix)]
    shown = tables["strata-table"]
    assert len(shown) == 1 + len(strata) + 1 and len(strata) == 5  # header, one row per stratum, the total
    p = truth_row["p_lockin"]
    assert p > 0  # the baseline's 6-DOF runs hold lock-ins: every share is a number
    for row, s in zip(shown[1:], strata.itertuples()):
        assert row == [str(s.bin), label(s.screen_class), f"{significant(s.lockin_margin_low)} – {significant(s.lockin_margin_high)}",
                       f"{s.n:,}", pct(s.weight), f"{s.truth_runs:,}", f"{s.n_lockin:,}", f"{int(s.screen_n_lockin):,}",
                       pct(s.weight * s.n_lockin / s.truth_runs / p)]  # fmt: skip
    assert shown[-1] == ["all", "", "", f"{truth['n']:,}", "100%", f"{truth['runs']:,}", f"{truth['n_lockin']:,}",
                         f"{screen['n_lockin']:,}", "100%"]  # fmt: skip


def test_colour_difference_is_ciede2000_and_the_old_palette_fails():
    # Sharma, Wu & Dalal (2005), Table 1: pairs 1, 7, 17, 25 and 34
    pairs = [((50, 2.6772, -79.7751), (50, 0, -82.7485), 2.0425), ((50, 0, 0), (50, -1, 2), 2.3669),
             ((50, 2.5, 0), (73, 25, -18), 27.1492), ((60.2574, -34.0099, 36.2677), (60.4626, -34.1751, 39.4387), 1.2644),
             ((2.0776, 0.0795, -1.1350), (0.9033, -0.0636, -0.5514), 0.9082)]  # fmt: skip
    for lab1, lab2, expected in pairs:
        assert float(ciede2000(lab1, lab2)) == pytest.approx(expected, abs=5e-5)
    assert lab(np.ones(3)) == pytest.approx([100, 0, 0], abs=1e-6)
    red, green = hex_rgb("#FF0000"), hex_rgb("#00FF00")
    assert difference(red, green, "deuteranopia") < 0.3 * difference(red, green)  # red and green run together
    before = {"persistent_lockin": hex_rgb("#D55E00"), "breakout": hex_rgb("#DE8F05")}  # seaborn colorblind 3 and 1
    assert any(closest_pair(before, v)[0] < least for v, least in CLASS_DIFFERENCE.items())
    assert set(CLASS_DIFFERENCE) == set(VISIONS)


def test_smallest_text_counts_tick_labels():
    fig, axes = new_figure()
    axes[0, 0].plot([0, 1], [0, 1])
    axes[0, 0].tick_params(labelsize=6)
    png_bytes(fig)  # tick labels exist once drawn
    assert smallest_text_pt(fig) == 6


def test_quantities_in_words_with_units():
    vehicle = load_campaign(CAMPAIGN, [])[1]
    cases = {"asymmetry.cn0": ("trim yawing-moment coefficient", "C_n0", "–"), "asymmetry.cg_offset.radius": ("c.g. offset radius", "", "ft"),
             "asymmetry.cg_offset_y_ft": ("c.g. offset y", "", "ft"), "entry.roll_rate_rad_s": ("roll rate", "p_i", "rad/s"),
             "mass.pitch_inertia_slug_ft2": ("pitch inertia", "I", "slug·ft²"), "aero.table.0.cma_per_rad": ("pitching-moment slope", "C_m_alpha", "1/rad"),
             "max_load_factor_g": ("max lateral load factor", "", "g"), "delta_p_max_q_rad_s": ("Δp at max q", "", "rad/s"),
             "lockin_margin": ("lock-in margin", "", "–")}  # fmt: skip
    for path, (words, symbol, unit) in cases.items():
        q = quantity(path, vehicle)
        assert (q.words, q.symbol, q.unit) == (words, symbol, unit), path
    assert quantity("asymmetry.cn0", vehicle).axis(-4) == "trim yawing-moment coefficient $C_{n0}$ (×10$^{-4}$)"
    assert quantity("asymmetry.cg_offset.radius").axis(-3) == "c.g. offset radius (×10$^{-3}$ ft)"


def test_one_percent_format(report):
    assert [pct(x) for x in (0.917, 0.92, 0.0320, 2.4e-5, 1.0, 0.0, 0.999999)] == ["91.7%", "92.0%", "3.20%", "0.00240%", "100%", "0%", "100%"]
    assert [pct(x) for x in (0.0034, 0.00369676, 0.099951)] == ["0.340%", "0.370%", "10.0%"]  # a zero that rounding makes is kept
    assert [significant(x) for x in (1.0014, 2.24e-5, 123456.0, -0.0371)] == ["1.00", "0.0000224", "123000", "-0.0371"]
    folder, _ = report
    cells = re.findall(r'<td class="num[^"]*">([^<]*%[^<]*)</td>', (folder / "index.html").read_text())
    assert cells
    for value in (v for cell in cells for v in re.findall(r"([\d.]+)%", cell)):
        digits = value.replace(".", "").lstrip("0")
        assert value in ("0", "100") or len(digits) == 3, f"{value}% in {cells}"


def test_paper_quick(tmp_path, capsys):
    out = tmp_path / "paper"
    assert main(["paper", "--quick", "--out", str(out), "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    figures_made = {"fig2.png", "fig3.png", "fig4.png", "fig6.png", "fig7.png", "fig8.png", "fig10.png"} | ({"fig5.png", "fig5b.png"} if HAVE_SIXDOF else set())
    assert set(record["figures"]) == figures_made
    for name in figures_made:
        assert not_blank(out / name) > 0.01, name
    html = (out / "index.html").read_text()
    for statement in ("0.000260", "0.000290", "0.000520", "0.000580", "0.715", "t = 35 sec"):
        assert statement in html
    assert record["ours"]["cn0"] == pytest.approx(0.000260, rel=0.01)  # the README's reproduction
    assert abs(record["ours"]["cm0"]) == pytest.approx(0.000520, rel=0.01)
    assert sorted(parse(html).images) == sorted(record["figures"])


def test_paper_without_the_sixdof_and_bad_input(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "tolerance.models.sixdof", None)  # as if the 6-DOF did not import
    out = tmp_path / "paper"
    assert main(["paper", "--quick", "--out", str(out), "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert not record["sixdof"] and "fig5.png" not in record["figures"] and len(record["figures"]) == 7
    assert "The 6-DOF is not available" in (out / "index.html").read_text()
    assert main(["paper", "--quick", "--config", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "p2")]) == 2
    assert main(["paper", "--quick", "--out", str(tmp_path / "paper" / "fig2.png")]) == 2  # a file, not a folder
    assert "not a folder" in capsys.readouterr().err and not (tmp_path / "p2").exists()


def test_trim_grid_inverts_eqs_23_24():
    cma = -0.0208
    delta0, phi = np.array([0.3, 0.715, 1.5]), (-90.0, 0.0, 135.0)
    columns = trim_grid(cma, delta0, phi)
    assert np.degrees(modified_trim_angle(columns[CM0], columns[CN0], cma)) == pytest.approx(np.tile(delta0, 3))
    assert np.degrees(modified_trim_orientation(columns[CM0], columns[CN0])) == pytest.approx(np.repeat(phi, 3))


def test_table_figure_draws_its_data(tmp_path):
    low, high = np.array([0.0, 1.0, 2.0]), np.array([1.0, 2.0, 3.0])
    p = np.array([0.1, 0.2, 0.3])
    fig = figures.table_probability(low, high, p, p - 0.05, p + 0.05, quantity("dwell_s"), 0.95, 0.2)
    (ax,) = fig.axes
    assert ax.get_ylim()[1] >= 0.35 and ax.get_xlim()[0] <= 0.0 and ax.get_xlim()[1] >= 3.0
    (tmp_path / "t.png").write_bytes(png_bytes(fig))
    assert not_blank(tmp_path / "t.png") > 0.01
