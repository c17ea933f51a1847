"""The package's layering, read from the source: no import cycle between subpackages, and
library code never imports the CLI (``pulslam.commands``).

Every ``import`` counts, also those inside functions (a lazy import is still a dependency).
"""

from __future__ import annotations

import ast
from collections import defaultdict
from itertools import pairwise
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "pulslam"
SUBPACKAGES = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()}


def _imports(path: Path) -> list[tuple[str, int]]:
    """Every absolute ``pulslam.…`` module name ``path`` imports, with its line."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.module, node.lineno))
            if node.module == "pulslam":  # from pulslam import sims
                out += [(f"pulslam.{alias.name}", node.lineno) for alias in node.names]
    return [(name, line) for name, line in out if name.startswith("pulslam.")]


def _subpackage(module: str) -> str | None:
    part = module.split(".")[1]
    return part if part in SUBPACKAGES else None


def _subpackage_edges() -> dict[str, dict[str, str]]:
    """``{importer: {imported: "file:line" of one such import}}`` between subpackages."""
    edges: dict[str, dict[str, str]] = defaultdict(dict)
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE)
        if len(rel.parts) < 2:
            continue  # a top-level module, not inside a subpackage
        source = rel.parts[0]
        for name, line in _imports(path):
            target = _subpackage(name)
            if target and target != source:
                edges[source].setdefault(target, f"{rel}:{line}")
    return edges


def _cycle(edges: dict[str, dict[str, str]]) -> list[str] | None:
    """One cycle of the graph as a list of nodes, or ``None``."""
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(edges.get(node, {})):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt):], nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        path.pop()
        state[node] = 2
        return None

    for start in sorted(edges):
        if start not in state and (found := visit(start)):
            return found
    return None


def test_cycle_finder_finds_a_cycle_and_accepts_a_dag() -> None:
    assert _cycle({"a": {"b": ""}, "b": {"c": ""}, "c": {"a": ""}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b": "", "c": ""}, "b": {"c": ""}}) is None


def test_no_import_cycle_between_subpackages() -> None:
    edges = _subpackage_edges()
    assert {"sims", "slam", "explore", "commands"} <= SUBPACKAGES
    assert "sims" in edges["slam"]  # the reader sees real imports, not an empty graph
    cycle = _cycle(edges)
    if cycle:
        hops = [f"{a} -> {b} ({edges[a][b]})" for a, b in pairwise(cycle)]
        raise AssertionError("import cycle between subpackages: " + "; ".join(hops))


def test_the_bottom_layers_import_nothing_above_them() -> None:
    edges = _subpackage_edges()
    assert set(edges.get("sims", {})) == set()
    assert set(edges.get("slam", {})) <= {"sims"}


def test_library_code_never_imports_the_cli() -> None:
    offenders = [
        f"{path.relative_to(PACKAGE)}:{line}"
        for path in PACKAGE.rglob("*.py")
        if path.relative_to(PACKAGE).parts[0] not in ("commands", "cli.py")
        for name, line in _imports(path)
        if name == "pulslam.commands" or name.startswith("pulslam.commands.")
    ]
    assert offenders == []
