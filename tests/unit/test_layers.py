"""The package's shape: every import of a tolerance module (at the top of a file or inside a
function; `if TYPE_CHECKING:` blocks, which never run, aside) goes to the same layer or one
below, no files import each other round a circle, and no file is over MAX_LINES lines
(issue 19)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "tolerance"
MAX_LINES = 400
# Layers from the bottom: a module may import its own layer and those below. Names are the first
# part of a module's path under tolerance/ ("tolerance" the package's own __init__).
LAYERS = [
    ("tolerance", "simd", "numba_cache", "units"),  # the version, numba's settings read at its import (vector width, cache folder), the units
    ("physics",),  # pure functions over arrays
    ("specs",),  # the input boundary (a vehicle's inertia check reads physics.inertia)
    ("models",),  # the roll models over batches, and a campaign checked against them
    ("campaign",),  # sampling, runs, estimators, stores
    ("critical", "bench"),
    ("gate", "reproduction"),
    ("report", "confirm"),  # the report of a run; a design answer confirmed by gated truth runs
    ("answers", "design", "api"),  # the Python API and its answers
    ("printing", "parser", "cli"),  # the command line
]
RANK = {name: rank for rank, names in enumerate(LAYERS) for name in names}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _type_checking(node: ast.If) -> bool:
    test = node.test
    return isinstance(test, ast.Name) and test.id == "TYPE_CHECKING" or isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"


def imports(path: Path, name: str | None = None) -> set[str]:
    """The tolerance modules `path` imports at run time: `m` for `from m import name`, the
    submodules alone for `from package import submodule, ...` (the package's __init__ is run
    first, but it is the package's own, no circle of files)."""
    name, found = name or module_name(path), set()
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, *([node.module] if node.module else [])])
            submodules = {f"{base}.{a.name}" for a in node.names if _is_module(f"{base}.{a.name}")}
            found.update(submodules if len(submodules) == len(node.names) else {base, *submodules})
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(path.read_text(), str(path)))
    return {m for m in found if m == "tolerance" or m.startswith("tolerance.")}


def _is_module(name: str) -> bool:
    path = PACKAGE.parent.joinpath(*name.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "tolerance"


FILES = sorted(PACKAGE.rglob("*.py"))
GRAPH = {module_name(p): {m for m in imports(p) if _is_module(m)} - {module_name(p)} for p in FILES}


def test_every_module_has_a_layer():
    assert {layer(m) for m in GRAPH} <= set(RANK), {layer(m) for m in GRAPH} - set(RANK)


def test_no_import_reaches_a_higher_layer():
    upward = sorted(f"{m} -> {t}" for m, targets in GRAPH.items() for t in targets if RANK[layer(t)] > RANK[layer(m)])
    assert not upward, "imports from a lower layer to a higher one:\n" + "\n".join(upward)


def test_no_circle_of_files():
    """Tarjan's strongly connected components of the import graph: each must be one file."""
    index, low, stack, on_stack, circles = {}, {}, [], set(), []

    def strongconnect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in GRAPH.get(v, ()):
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in sorted(GRAPH):
        if v not in index:
            strongconnect(v)
    assert not circles, f"files that import each other round a circle: {circles}"


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(PACKAGE.parent)))
def test_no_file_over_the_limit(path):
    lines = len(path.read_text().splitlines())
    assert lines <= MAX_LINES, f"{path.relative_to(PACKAGE.parent)} has {lines} lines (at most {MAX_LINES}): split it by what it holds"


def test_the_checker_sees_what_it_should(tmp_path):
    """The checker itself: an import inside a function and a relative one are found, one under
    TYPE_CHECKING is not, and `from package import module` names the module."""
    assert "tolerance.specs.limits" in GRAPH["tolerance.api"]  # imported inside Campaign.describe
    probe = tmp_path / "probe.py"
    probe.write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from tolerance.cli import main\n"
                     "def f():\n    from tolerance.gate import evaluate\n    from . import batch\n")
    assert imports(probe, "tolerance.models.probe") == {"tolerance.gate", "tolerance.models.batch"}
