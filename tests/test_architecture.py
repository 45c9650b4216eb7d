"""The package's import graph: no cycle, and data flows one way (tables -> index -> site ->
release), with the body model and file formats below everything that uses them.

Every module of ``motiondb/`` is parsed (not imported); an import anywhere in it (module level or
inside a function) is an edge. ``from motiondb.x import y`` is an edge to ``motiondb.x.y`` when
that is a module, else to ``motiondb.x``; relative imports are resolved the same way.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

from motiondb.resources import PROJECT_ROOT

PACKAGE = PROJECT_ROOT / "motiondb"

FORBIDDEN = (
    ("motiondb.db", ("motiondb.web", "motiondb.release")),
    ("motiondb.release", ("motiondb.web",)),
    ("motiondb.web", ("motiondb.release",)),
    ("motiondb.db.query", ("motiondb.db.index", "motiondb.db.search")),
    *(
        (low, tuple(f"motiondb.{high}" for high in (
            "recon", "analysis", "media", "raw", "db", "web", "release")))
        for low in ("motiondb.formats", "motiondb.body")
    ),
)
"""(importer, what it may not import): each a module or a package and everything below it."""



def _modules() -> dict[str, Path]:
    """Every module of the package by dotted name (a package by its own name)."""
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PROJECT_ROOT).with_suffix("").parts
        found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


MODULES = _modules()


def _resolved(name: str) -> str | None:
    """The package's module ``name`` is, or is inside (``a.b.c`` -> ``a.b`` for a name ``c`` in
    module ``a.b``); None outside the package."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _imports(module: str, path: Path) -> Iterator[str]:
    """The package's modules that ``module`` imports, anywhere in its source."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, *([base] if base else [])])
            targets = [f"{base}.{alias.name}" for alias in node.names]
        else:
            continue
        for target in targets:
            found = _resolved(target)
            if found is not None and found != module:
                yield found


GRAPH = {module: sorted(set(_imports(module, path))) for module, path in MODULES.items()}


def _within(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def _cycle(graph: dict[str, list[str]]) -> list[str] | None:
    """One cycle of the graph as its modules in order (the first repeated at the end), or None."""
    state: dict[str, str] = {}  # "open" on the current path, "done" when fully explored
    path: list[str] = []

    def visit(module: str) -> list[str] | None:
        state[module] = "open"
        path.append(module)
        for target in graph.get(module, ()):
            if state.get(target) == "open":
                return [*path[path.index(target):], target]
            if target not in state and (found := visit(target)) is not None:
                return found
        path.pop()
        state[module] = "done"
        return None

    for module in sorted(graph):
        if module not in state and (found := visit(module)) is not None:
            return found
    return None


def test_the_parser_sees_the_package() -> None:
    assert "motiondb.db.index" in GRAPH["motiondb.db.search"]
    assert "motiondb.db.tables" in GRAPH["motiondb.db.index"]
    assert "motiondb.db.tables" in GRAPH["motiondb.privacy"]  # from motiondb.db.tables import …
    assert "motiondb.db.tables" in GRAPH["motiondb.db.catalog"]  # from motiondb.db import tables
    assert "motiondb.db.index" in GRAPH["motiondb.commands.query"]


def test_cycle_finder_reports_the_cycle() -> None:
    graph = {"a": ["b"], "b": ["c"], "c": ["a", "d"], "d": []}
    assert _cycle(graph) == ["a", "b", "c", "a"]
    assert _cycle({"a": ["b"], "b": []}) is None


def test_no_import_cycle() -> None:
    cycle = _cycle(GRAPH)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


@pytest.mark.parametrize(("importer", "forbidden"), [
    pytest.param(importer, forbidden, id=importer) for importer, forbidden in FORBIDDEN
])
def test_layers_import_one_way(importer: str, forbidden: tuple[str, ...]) -> None:
    wrong = sorted(
        f"{module} imports {target}"
        for module, targets in GRAPH.items() if _within(module, importer)
        for target in targets if any(_within(target, f) for f in forbidden)
    )
    assert not wrong, wrong


def test_the_site_builds_no_database() -> None:
    """The site reads the index the index rule built: no module of web/ creates a database."""
    makers = {"build_index", "annotations_database"}
    found = []
    for module, path in MODULES.items():
        if not _within(module, "motiondb.web"):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            name = node.attr if isinstance(node, ast.Attribute) else getattr(node, "id", None)
            owner = getattr(getattr(node, "value", None), "id", None)
            if name in makers or (owner == "duckdb" and name == "connect"):
                found.append(f"{module}:{node.lineno}: {name}")
    assert not found, found
