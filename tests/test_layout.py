"""The engine's layout, read from the source: what ``cargo_opt.hybrid`` imports, cycles, module sizes.

``hybrid`` is the model-agnostic machinery: it never imports the model, the
analysis, the optimiser, the problem files or the reports. Its units (the
subpackages ``simulation``, ``node_flows``, ``shooting``, ``compiled`` and
the top-level modules) import each other without cycles, and so do its
modules at run time (imports under ``TYPE_CHECKING`` are for annotations
only). No module is longer than ``MAX_LINES``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import cargo_opt

PACKAGE = Path(cargo_opt.__file__).parent
HYBRID = PACKAGE / "hybrid"
#: What the machinery must not depend on.
FORBIDDEN = ("models", "analysis", "optimisation", "problems", "report")
#: The longest module, in lines ("about 600").
MAX_LINES = 620


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(path): path for path in sorted(HYBRID.rglob("*.py"))}


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(path: Path, runtime_only: bool) -> set[str]:
    """The modules ``path`` imports (``from pkg import name`` counts as pkg.name when that is a module)."""
    tree = ast.parse(path.read_text())
    skipped = set()
    if runtime_only:
        for node in ast.walk(tree):
            if isinstance(node, ast.If) and _is_type_checking(node):
                skipped.update(id(child) for stmt in node.body for child in ast.walk(stmt))
    found = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                candidate = f"{node.module}.{alias.name}"
                found.add(candidate if candidate in MODULES else node.module)
    return found


def _unit(module: str) -> str:
    """The unit a module of hybrid belongs to: its subpackage, or itself at the top level."""
    return ".".join(module.split(".")[:3])


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the directed graph, as a path of nodes, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for successor in sorted(graph.get(node, ())):
            if state.get(successor) == 1:
                return stack[stack.index(successor):] + [successor]
            if successor not in state:
                found = visit(successor)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_hybrid_never_imports_the_model_analysis_optimiser_problems_or_reports():
    offending = [f"{module} imports {imported}" for module, path in MODULES.items()
                 for imported in _imports(path, runtime_only=False)
                 if imported.startswith(tuple(f"cargo_opt.{name}" for name in FORBIDDEN))]
    assert not offending, offending


def test_no_import_cycles_between_the_units_of_hybrid():
    graph: dict[str, set[str]] = {}
    for module, path in MODULES.items():
        if module == "cargo_opt.hybrid":
            continue  # the package's own re-exports
        for imported in _imports(path, runtime_only=False):
            if imported in MODULES and imported != "cargo_opt.hybrid" and _unit(imported) != _unit(module):
                graph.setdefault(_unit(module), set()).add(_unit(imported))
    assert _cycle(graph) is None, _cycle(graph)


def test_no_import_cycles_between_the_modules_of_hybrid_at_run_time():
    graph = {module: {imported for imported in _imports(path, runtime_only=True) if imported in MODULES}
             for module, path in MODULES.items()}
    assert _cycle(graph) is None, _cycle(graph)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_module_is_longer_than_about_600_lines(module):
    lines = len(MODULES[module].read_text().splitlines())
    assert lines <= MAX_LINES, f"{module}: {lines} lines"


def test_the_checks_see_the_engine():
    # the tests above read what they should: every subpackage, and imports resolved to modules
    assert {"cargo_opt.hybrid.simulation", "cargo_opt.hybrid.node_flows", "cargo_opt.hybrid.shooting",
            "cargo_opt.hybrid.compiled"} <= set(MODULES)
    assert "cargo_opt.hybrid.compiled.library" in _imports(MODULES["cargo_opt.hybrid.compiled"], runtime_only=True)
