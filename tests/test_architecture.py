"""The import rule of ARCHITECTURE.md, checked on every module's imports (top-level and inside functions) with ast."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from conftest import ROOT

PACKAGE = ROOT / "imuchar_helpers"
FOUNDATION = {"errors", "units", "metrics", "progress"}
#: layer -> the layers its modules may import (besides their own, the standard library and third-party packages).
ALLOWED = {
    "foundation": set(),
    "io": {"foundation"},
    "analysis": {"foundation"},
    "plotting": {"foundation", "analysis"},
    "chapters": {"foundation", "io", "analysis", "plotting"},
    "pipeline": {"foundation", "io", "analysis"},  # the chapters run as notebooks, never imported
    "replica": {"foundation", "io", "analysis"},  # the synthetic-data generator (make data)
    "package": {"foundation"},
}
#: Imports that break the rule today, each with the change that removes it. Emptied as they go.
KNOWN_EXCEPTIONS: set[tuple[str, str]] = set()  # none: every edge follows the rule


def _module_name(path: Path, root: Path = ROOT) -> str:
    parts = path.relative_to(root).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _layer(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1:
        return "package"
    return "foundation" if parts[1] in FOUNDATION else parts[1]


def _imports(path: Path, root: Path = ROOT) -> set[str]:
    """Every imuchar_helpers module ``path`` imports, anywhere in the file, relative imports resolved."""
    module = _module_name(path, root)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                found.add(".".join(base + ([node.module] if node.module else [])))
            elif node.module == "imuchar_helpers":  # from imuchar_helpers import progress: the submodules named
                found.update(f"imuchar_helpers.{alias.name}" for alias in node.names)
            else:
                found.add(node.module)
    return {name for name in found if name == "imuchar_helpers" or name.startswith("imuchar_helpers.")}


def _edges() -> set[tuple[str, str]]:
    return {(_module_name(path), target) for path in sorted(PACKAGE.rglob("*.py")) for target in _imports(path)}


def _broken(edges) -> list[str]:
    out = []
    for source, target in sorted(edges):
        layer, other = _layer(source), _layer(target)
        if layer not in ALLOWED:
            out.append(f"{source}: a top-level module without a layer; give it one here and in ARCHITECTURE.md")
        elif other != layer and other not in ALLOWED[layer]:
            out.append(f"{source} ({layer}) imports {target} ({other}); {layer} may import {', '.join(sorted(ALLOWED[layer])) or 'nothing of the project'}")
    return out


def test_every_module_imports_only_the_layers_below_it():
    broken = _broken(_edges() - KNOWN_EXCEPTIONS)
    assert not broken, "the import rule of ARCHITECTURE.md is broken:\n  " + "\n  ".join(broken)


def test_the_known_exceptions_still_exist():
    """An exception that no longer occurs is deleted from KNOWN_EXCEPTIONS, so the rule only gets stricter."""
    assert KNOWN_EXCEPTIONS <= _edges(), f"remove from KNOWN_EXCEPTIONS: {sorted(KNOWN_EXCEPTIONS - _edges())}"


def test_the_checker_sees_imports_inside_functions_and_relative_ones(tmp_path):
    folder = tmp_path / "imuchar_helpers" / "analysis"
    folder.mkdir(parents=True)
    fake = folder / "probe.py"
    fake.write_text("import numpy\nfrom .allan import x\n\ndef f():\n    from ..io import reading\n    import imuchar_helpers.chapters.model\n")
    found = _imports(fake, tmp_path)
    assert found == {"imuchar_helpers.analysis.allan", "imuchar_helpers.io", "imuchar_helpers.chapters.model"}
    broken = _broken({("imuchar_helpers.analysis.probe", target) for target in found})
    assert len(broken) == 2 and "analysis may import foundation" in broken[0]


# ---------------------------------------------------------------------------------------------------------------
# No import cycle, no private name across modules (issue 23)


def _modules(root: Path = ROOT) -> dict[str, Path]:
    """Every module of the package by its dotted name (a package by its ``__init__.py``)."""
    return {_module_name(path, root): path for path in sorted((root / "imuchar_helpers").rglob("*.py"))}


def _import_sites(path: Path, modules: dict[str, Path], root: Path = ROOT) -> list[tuple[str, int, str | None]]:
    """(imported module, line, imported name) for every import of the package in ``path``, at module level or inside
    a function; ``from X import y`` names the module ``X.y`` when that is a module (name None), else ``X`` and ``y``."""
    module = _module_name(path, root)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    sites = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                name = alias.name
                while name and name not in modules:
                    name = name.rpartition(".")[0]
                if name:
                    sites.append((name, node.lineno, None))
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            if base not in modules:
                continue
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                sites.append((sub, node.lineno, None) if sub in modules else (base, node.lineno, alias.name))
    return sites


def _cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted, in sorted order."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in sorted(graph.get(node, {})):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return sorted(found)


def _one_cycle(graph: dict[str, dict[str, int]], component: list[str]) -> str:
    """A shortest cycle through the component's first module, each step with the line of its import."""
    start, members = component[0], set(component)
    paths = {start: [start]}
    queue = [start]
    while queue:
        node = queue.pop(0)
        for other in sorted(graph[node]):
            if other == start:
                steps = paths[node] + [start]
                return " -> ".join(f"{a} (line {graph[a][b]})" for a, b in zip(steps, steps[1:])) + f" -> {start}"
            if other in members and other not in paths:
                paths[other] = paths[node] + [other]
                queue.append(other)
    return ", ".join(component)


def _import_graph(root: Path = ROOT) -> dict[str, dict[str, int]]:
    """module -> {module it imports: the line of the first such import}, self-imports aside."""
    modules = _modules(root)
    graph: dict[str, dict[str, int]] = {name: {} for name in modules}
    for name, path in modules.items():
        for target, line, _ in _import_sites(path, modules, root):
            if target != name:
                graph[name].setdefault(target, line)
    return graph


def _private_imports(root: Path = ROOT) -> list[str]:
    """Every ``_private`` name a module imports from another module of the package."""
    modules = _modules(root)
    out = []
    for name, path in modules.items():
        for target, line, imported in _import_sites(path, modules, root):
            leaf = imported if imported is not None else target.rpartition(".")[2]
            if target != name and leaf.startswith("_") and not leaf.startswith("__"):
                out.append(f"{path.relative_to(root)}:{line} imports {leaf} from {target}")
    return out


@pytest.mark.xfail(strict=False, reason="until the house's splits merge")
def test_no_import_cycle_between_modules():
    """Module-level and function-level imports both count: a deferred import hides a cycle, it does not remove it."""
    graph = _import_graph()
    cycles = [f"{', '.join(component)}; e.g. {_one_cycle(graph, component)}" for component in _cycles(graph)]
    assert not cycles, (f"{len(cycles)} import cycle(s) (each module with the line of its import of the next); "
                        "move the shared code down so the imports form a DAG:\n  " + "\n  ".join(cycles))


@pytest.mark.xfail(strict=False, reason="until the house's splits merge")
def test_no_private_name_is_imported_from_another_module():
    """A name shared between modules is public in the module that owns it; a private one stays in its module."""
    found = _private_imports()
    assert not found, (f"{len(found)} private import(s); make the name public in the module that owns it, or move the "
                       "code there:\n  " + "\n  ".join(found))


def test_the_cycle_and_private_checks_see_deferred_relative_and_submodule_imports(tmp_path):
    package = tmp_path / "imuchar_helpers"
    (package / "layer").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "layer" / "__init__.py").write_text("from imuchar_helpers.layer.a import f\n")
    (package / "layer" / "a.py").write_text("from .b import g\n\ndef f():\n    return g()\n")
    (package / "layer" / "b.py").write_text("def g():\n    from imuchar_helpers.layer import c\n    return c\n")
    (package / "layer" / "c.py").write_text("import imuchar_helpers.layer.a\n"
                                            "from imuchar_helpers.layer.a import _hidden\n")
    (package / "layer" / "d.py").write_text("from . import _tools\nfrom .a import __doc__\n")
    (package / "layer" / "_tools.py").write_text("_own = 1\n")
    graph = _import_graph(tmp_path)
    assert graph["imuchar_helpers.layer.b"] == {"imuchar_helpers.layer.c": 2}
    cycles = _cycles(graph)
    assert cycles == [["imuchar_helpers.layer.a", "imuchar_helpers.layer.b", "imuchar_helpers.layer.c"]]
    assert _one_cycle(graph, cycles[0]) == ("imuchar_helpers.layer.a (line 1) -> imuchar_helpers.layer.b (line 2) -> "
                                            "imuchar_helpers.layer.c (line 1) -> imuchar_helpers.layer.a")
    assert _private_imports(tmp_path) == [
        "imuchar_helpers/layer/c.py:2 imports _hidden from imuchar_helpers.layer.a",
        "imuchar_helpers/layer/d.py:1 imports _tools from imuchar_helpers.layer._tools",
    ]
