"""Where README.md and docs/*.md quote a figure, and whether each quote is what was recorded.

The docs tie what they quote to the record (docs/figures.json) in three ways:

- a number followed at once by `<!--#ID.KEY-->` quotes the value KEY of figure ID, rounded as
  printed (a `%` after it makes it a percentage); `(to be measured)<!--#ID.KEY-->` stands for a
  figure not recorded yet (an expensive one, a timing), printed once it is;
- `<!--figure ID-->` ... `<!--/figure-->` around a console block or a table quotes the whole
  output of figure ID, compared by format: the same lines and words, the same numbers (numbers in
  the figure's timing lines only by count);
- `<!--exempt REASON-->` ... `<!--/exempt-->` holds numbers that are not figures (REASON one of
  EXEMPT), as inline code (commands, paths, config values) and code blocks other than console
  blocks do; `12<!--REASON-->` right after a number exempts that one. Markers inside an exempt
  region are still checked. Equation and figure numbers, compounds such as `6-DOF` or `12.5-ms`,
  years and dates, exit codes and ordered lists' item numbers are not read as numbers.

Every other number is an untied figure, which the check refuses. A config value, a default or a
named constant of the package is tied, not exempted: the `config-*`, `defaults` and `constants`
figures read them from their sources (scripts/figures/inputs.py), as `paper` reads the paper's
figures from the acceptance tests.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

from .numbers import NUMBER, parse, read, render

ROOT = Path(__file__).resolve().parents[2]
RECORD = ROOT / "docs" / "figures.json"
REFRESH = "python scripts/docs_figures.py"
EXEMPT = {
    "equation": "constants and steps of a derivation or formula",
    "paper": "the 1969 paper's published values, cited as such",
    "input": "values a user gives: configs, options, defaults, protocol fields",
    "history": "measurements of earlier versions, kept as the reason for a design choice, dated by what they compare",
}
PENDING = "(to be measured)"  # in place of the number of a figure not recorded yet (expensive or a timing)
INLINE = re.compile(r"<!--(?:" + "|".join(EXEMPT) + r")-->")  # one number exempt: `12<!--history-->`
MARKER = re.compile(r"<!--#(?P<id>[\w\-]+(?:\.[\w\-]+)*)\.(?P<key>[\w\-]+)-->")
REGION = re.compile(r"^<!--(?P<kind>figure|exempt) (?P<arg>[\w.\-]+)-->\n(?P<body>.*?)^<!--/(?P=kind)-->$", re.S | re.M)
INLINE_CODE = re.compile(r"`(?:[^`\n]|\n(?!\n))*`")  # inline code may run onto the next line, not past a paragraph
FENCE = re.compile(r"^(?P<indent>[ \t]*)```(?P<lang>\w*)\n.*?^(?P=indent)```$", re.S | re.M)  # in a list item too
# not figures: equation/figure numbers, compounds (6-DOF, 12.5-ms, AVX-512), years, exit codes, link targets
RULES = [
    re.compile(r"\b(?:Eqs?|Figs?)\.\s*\d+[a-c]?(?:\s*(?:[–\-]|,|and|via|/|or)\s*\d+[a-c]?)*"),
    re.compile(r"\d[\d.]*-(?=[A-Za-z])|(?<=[A-Za-z]-)\d+|(?<=[A-Za-z])\d+"),
    re.compile(r"(?<![\d,.])(?:19[5-9]\d|20[0-4]\d)(?:-[01]\d(?:-[0-3]\d)?)?(?!\d|[,.]\d)"),  # years and dates
    re.compile(r"\bexit(?:s|\s+codes?)?\s*\(?\d+(?:(?:,\s*|\s+or\s+|\s+and\s+|\s+on\s+\w+,\s*)\d+)*"),  # exit codes
    re.compile(r"\]\([^)]*\)"),
    re.compile(r"<!--.*?-->", re.S),
    re.compile(r"^#+ .*$", re.M),
    re.compile(r"^\s*\d+\.(?= )", re.M),  # an ordered list's item numbers
]


@dataclass(frozen=True)
class Quote:
    file: str
    line: int
    printed: str
    figure: str
    key: str
    start: int  # offset of the printed number in the file


@dataclass(frozen=True)
class Region:
    file: str
    line: int
    figure: str
    body: str
    start: int  # offset of the body
    end: int


@dataclass(frozen=True)
class Untied:
    file: str
    line: int
    printed: str
    context: str

    @property
    def key(self) -> str:
        return f"{self.context}⟨{self.printed}⟩"


def doc_files(root: Path = ROOT) -> list[Path]:
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


def _mask(text: str, spans: list[tuple[int, int]]) -> str:
    chars = list(text)
    for start, end in spans:
        for i in range(start, end):
            if chars[i] != "\n":
                chars[i] = " "
    return "".join(chars)


def scan(path: Path, root: Path = ROOT) -> tuple[list[Quote], list[Region], list[Untied], list[str]]:
    """The quotes, figure regions and untied numbers of one doc, and its errors of form."""
    text = path.read_text()
    name = path.relative_to(root).as_posix()
    line = lambda offset: text.count("\n", 0, offset) + 1  # noqa: E731
    errors, regions, spans = [], [], []
    for match in REGION.finditer(text):
        spans.append(match.span())
        if match["kind"] == "figure":
            regions.append(Region(name, line(match.start()), match["arg"], match["body"], match.start("body"), match.end("body")))
        elif match["arg"] not in EXEMPT:
            errors.append(f"{name}:{line(match.start())}: exempt reason {match['arg']!r} is not one of {sorted(EXEMPT)}")
    figures = [(m.start(), m.end()) for m in REGION.finditer(text) if m["kind"] == "figure"]
    inside = lambda offset: any(a <= offset < b for a, b in spans)  # noqa: E731
    in_figure = lambda offset: any(a <= offset < b for a, b in figures)  # noqa: E731
    code = [m.span() for m in INLINE_CODE.finditer(text)]  # a marker in inline code is its syntax, shown
    for match in FENCE.finditer(text):
        if match["lang"] == "console" and not inside(match.start()):
            errors.append(f"{name}:{line(match.start())}: a console block that is no figure: put it in <!--figure ID--> ... <!--/figure-->")
        spans.append(match.span())
    masked = _mask(text, spans)
    masked = _mask(masked, [m.span() for m in INLINE_CODE.finditer(masked)])
    quotes = []
    for match in MARKER.finditer(text):
        if any(a <= match.start() < b for a, b in code):
            continue
        if text.endswith(PENDING, 0, match.start()):
            quotes.append(Quote(name, line(match.start()), PENDING, match["id"], match["key"], match.start() - len(PENDING)))
            continue
        number = _number_before(text, match.start())
        if number is None or in_figure(match.start()):
            errors.append(f"{name}:{line(match.start())}: marker {match.group(0)} does not follow a number")
            continue
        quotes.append(Quote(name, line(match.start()), number.group(0), match["id"], match["key"], number.start()))
    quoted = {q.start for q in quotes} | {n.start() for n in _followed_by(text, INLINE, code)}
    for rule in RULES:
        masked = _mask(masked, [m.span() for m in rule.finditer(masked)])
    untied = []
    for match in NUMBER.finditer(masked):
        start = match.start() + len(match.group(0)) - len(match.group(0).lstrip())
        if start in quoted or any(q.start <= start < q.start + len(q.printed) for q in quotes):
            continue
        # the words before it on its line, numbers as `#` (so that a refresh of a figure beside it keeps the key)
        before = NUMBER.sub("#", re.sub(r"<!--.*?-->", "", text[max(0, start - 80) : start]).split("\n")[-1])
        untied.append(Untied(name, line(start), text[start : match.end()], " ".join(before.split())[-30:]))
    return quotes, regions, untied, errors


def _number_before(text: str, offset: int) -> re.Match | None:
    """The number that ends at `offset`, if one does."""
    number = NUMBER.search(text, max(0, offset - 40), offset)
    while number and number.end() != offset:
        number = NUMBER.search(text, number.start() + 1, offset)
    return number


def _followed_by(text: str, mark: re.Pattern, code: list[tuple[int, int]]) -> list[re.Match]:
    """The numbers that `mark` follows at once (outside inline code)."""
    found = (_number_before(text, m.start()) for m in mark.finditer(text) if not any(a <= m.start() < b for a, b in code))
    return [number for number in found if number]


def load_record(path: Path = RECORD) -> dict:
    return json.loads(path.read_text()) if path.exists() else {"figures": {}}


def _shape(text: str) -> list[tuple[str, list[str]]]:
    """Each line as (its words with the numbers cut out, its numbers)."""
    out = []
    for raw in text.strip("\n").splitlines():
        found = [m.group(0) for m in NUMBER.finditer(raw)]
        out.append((NUMBER.sub("#", raw).rstrip(), found))
    return out


def region_errors(region: Region, figure: dict) -> list[str]:
    """A region against its figure's recorded output: the same words, and the same numbers
    outside the figure's timing lines."""
    where = f"{region.file}:{region.line}: figure {region.figure}"
    body = re.sub(r"^```\w*\n|^```\n?", "", region.body, flags=re.M)
    doc, recorded = _shape(body), _shape(figure["quoted"])
    if len(doc) != len(recorded):
        return [f"{where}: {len(doc)} lines where the record has {len(recorded)}"]
    timing = [re.compile(p) for p in figure.get("timing_lines", [])]
    errors = []
    for n, ((words, nums), (rwords, rnums), raw) in enumerate(zip(doc, recorded, figure["quoted"].strip("\n").splitlines()), 1):
        if words != rwords or len(nums) != len(rnums):
            errors.append(f"{where}, line {n}: {words!r} where the record has {rwords!r}")
        elif nums != rnums and not (figure.get("timing") or any(p.search(raw) for p in timing)):
            errors.append(f"{where}, line {n}: {nums} where the record has {rnums}")
    return errors


def quote_errors(quote: Quote, record: dict) -> list[str]:
    where = f"{quote.file}:{quote.line}: {quote.printed}<!--#{quote.figure}.{quote.key}-->"
    figure = record["figures"].get(quote.figure)
    if quote.printed == PENDING:  # a figure not yet measured quotes nothing; once recorded it must be printed
        return [f"{where}: recorded now: `{REFRESH} --only derived` prints it"] if figure else []
    if figure is None:
        return [f"{where}: no figure {quote.figure!r} in the record"]
    if quote.key not in figure["values"]:
        return [f"{where}: figure {quote.figure} records no {quote.key!r} (it has {sorted(figure['values'])})"]
    value = figure["values"][quote.key]
    if not parse(quote.printed).agrees(value):
        return [f"{where}: the record has {value!r} (it would print {render(quote.printed, value)})"]
    return []


def check(root: Path = ROOT, record: dict | None = None) -> list[str]:
    """Every error of the docs against the record; empty when every quote is true."""
    record = load_record(root / "docs" / "figures.json") if record is None else record
    errors = []
    for path in doc_files(root):
        quotes, regions, untied, form = scan(path, root)
        errors += form
        for quote in quotes:
            errors += quote_errors(quote, record)
        for region in regions:
            figure = record["figures"].get(region.figure)
            errors += region_errors(region, figure) if figure else [f"{region.file}:{region.line}: no figure {region.figure!r} in the record"]
        for number in untied:
            errors.append(f"{number.file}:{number.line}: {number.printed} (after {number.context!r}) is tied to no figure: "
                          "follow it with <!--#ID.KEY--> of a recorded figure, or exempt it (<!--exempt REASON--> region, or <!--REASON--> after it)")
    return errors


def rewrite(root: Path = ROOT, record: dict | None = None) -> list[str]:
    """Print every quote again from the record (markers and regions); the files changed."""
    record = load_record(root / "docs" / "figures.json") if record is None else record
    changed = []
    for path in doc_files(root):
        text = path.read_text()
        quotes, regions, _, _ = scan(path, root)
        edits = []
        for quote in quotes:
            figure = record["figures"].get(quote.figure, {})
            if quote.key in figure.get("values", {}):
                value = figure["values"][quote.key]
                printed = f"{value:,.4g}" if quote.printed == PENDING else render(quote.printed, value)
                edits.append((quote.start, quote.start + len(quote.printed), printed))
        for region in regions:
            figure = record["figures"].get(region.figure)
            if figure:
                fence = re.match(r"```(\w*)\n", region.body)
                body = figure["quoted"].strip("\n") + "\n"
                edits.append((region.start, region.end, f"```{fence[1]}\n{body}```\n" if fence else body))
        new = text
        for start, end, replacement in sorted(edits, reverse=True):
            new = new[:start] + replacement + new[end:]
        if new != text:
            path.write_text(new)
            changed.append(path.relative_to(root).as_posix())
    return changed


__all__ = ["check", "rewrite", "scan", "read", "REFRESH"]
