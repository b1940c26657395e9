"""The import rule of ARCHITECTURE.md, checked on every module's imports (top-level and inside functions) with ast;
the thesis kept a plug-in: nothing outside imuchar_helpers/thesis imports it or names its devices; and the notebooks
import only the chapters layer (the plug-in only in the cells its hook guards).
"""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

from conftest import ROOT

PACKAGE = ROOT / "imuchar_helpers"
FOUNDATION = {"errors", "units", "metrics", "metric_records", "fleet_metrics", "json_contract", "progress", "plugins",
              "terms"}
#: layer -> the layers its modules may import (besides their own, the standard library and third-party packages).
ALLOWED = {
    "foundation": set(),
    "io": {"foundation"},
    "analysis": {"foundation"},
    "plotting": {"foundation", "analysis"},
    "chapters": {"foundation", "io", "analysis", "plotting"},
    "pipeline": {"foundation", "io", "analysis"},  # the chapters run as notebooks, never imported
    # the thesis as a plug-in (its replica, tables, chapter parts, front-page section): reached through plugins.py only
    "thesis": {"foundation", "io", "analysis", "plotting", "chapters"},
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
            out.append(f"{source} ({layer}) imports {target} ({other}); {layer} may import "
                       f"{', '.join(sorted(ALLOWED[layer])) or 'nothing of the project'}")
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
    fake.write_text("import numpy\nfrom .allan import x\n\ndef f():\n    from ..io import reading\n    import "
                    "imuchar_helpers.chapters.model\n")
    found = _imports(fake, tmp_path)
    assert found == {"imuchar_helpers.analysis.allan", "imuchar_helpers.io", "imuchar_helpers.chapters.model"}
    broken = _broken({("imuchar_helpers.analysis.probe", target) for target in found})
    assert len(broken) == 2 and "analysis may import foundation" in broken[0]


# --------------------------------------------------------------------------- the thesis as a plug-in

#: The plug-in's package: nothing outside it imports it (device-neutral code goes through imuchar_helpers.plugins).
PLUGIN = "imuchar_helpers.thesis"
#: What device-neutral code may not name: the plug-in's reference and its devices.
PLUGIN_WORDS = re.compile(r"epson|sbg|thesis", re.IGNORECASE)
#: The hook's name, the only mention allowed: the manifest key ``thesis`` as a quoted key, a field or keyword
#: (``thesis: bool``, ``thesis=``, ``run.thesis``, ``thesis = false``), the registry's module name, or the Makefile's
#: plug-in.
HOOK_NAME = re.compile(r'"thesis"|(?<![\w.])thesis(?=\s*(?::\s*bool\b|=))|(?<=\.)thesis\b|imuchar_helpers\.thesis\b'
                       r"|^REPLICA_PLUGIN := thesis$")
#: Mentions that remain, each with the change that removes it. Emptied as they go.
KNOWN_MENTIONS: set[tuple[str, str]] = set()
#: Notebooks that import the plug-in outside its guarded cells (none now; emptied as they go).
KNOWN_NOTEBOOK_IMPORTS: set[str] = set()


def test_nothing_outside_the_plugin_imports_it():
    outside = sorted(f"{source} imports {target}" for source, target in _edges()
                     if (target == PLUGIN or target.startswith(PLUGIN + ".")) and not source.startswith(PLUGIN))
    assert not outside, ("only imuchar_helpers.plugins reaches the thesis (by name, at run time):\n  "
                         + "\n  ".join(outside))


def _mentions(text: str) -> list[str]:
    """Each line of ``text`` that names the plug-in's reference or devices other than by the hook's name."""
    return [line.strip() for line in text.splitlines() if PLUGIN_WORDS.search(HOOK_NAME.sub("", line))]


def _device_neutral_files() -> list[Path]:
    suffixes = {".py", ".json", ".toml", ".md", ".tpl", ".j2"}
    files = [p for p in PACKAGE.rglob("*") if p.is_file() and p.suffix in suffixes
             and "__pycache__" not in p.parts and not p.relative_to(PACKAGE).parts[0] == "thesis"]
    return sorted(files) + [ROOT / "Makefile"]


def _known(path: Path, line: str) -> bool:
    where = path.relative_to(ROOT).as_posix()
    return any(where == file and phrase in line for file, phrase in KNOWN_MENTIONS)


def test_device_neutral_code_names_only_the_hook():
    found = [f"{path.relative_to(ROOT)}: {line}" for path in _device_neutral_files()
             for line in _mentions(path.read_text(encoding="utf-8")) if not _known(path, line)]
    assert not found, ("device-neutral code names the thesis or its devices; move it into imuchar_helpers/thesis "
                       "and reach it through imuchar_helpers/plugins.py:\n  " + "\n  ".join(found))


def test_the_known_mentions_still_exist():
    """A mention that no longer occurs is deleted from KNOWN_MENTIONS, so the rule only gets stricter."""
    gone = [(file, phrase) for file, phrase in sorted(KNOWN_MENTIONS)
            if phrase not in (ROOT / file).read_text(encoding="utf-8")]
    assert not gone, f"remove from KNOWN_MENTIONS: {gone}"


def test_the_hook_name_check_tells_the_hook_from_the_reference():
    assert _mentions('REGISTRY = {"thesis": "imuchar_helpers.thesis"}\n    thesis: bool\n') == []
    assert _mentions('thesis=_flag(entry, "thesis")') == []
    assert _mentions("if run.thesis:\n    thesis = false   # a plug-in's key") == []
    assert _mentions("the thesis's Table 1") and _mentions('DEVICES = ("epson", "sbg")')
    assert _mentions("thesis_table2(x)")


def _code_cells(notebook: Path) -> list[str]:
    """The source of each code cell of ``notebook``, in order."""
    cells = json.loads(notebook.read_text(encoding="utf-8"))["cells"]
    return ["".join(cell["source"]) for cell in cells if cell["cell_type"] == "code"]


def _plugin_cells(notebook: Path) -> list[tuple[bool, str]]:
    """(whether the cell goes through the hook's guard, its source) of each code cell that imports the plug-in."""
    return [('plugin_part("thesis"' in source, source) for source in _code_cells(notebook) if PLUGIN in source]


def test_notebooks_import_the_plugin_only_in_its_guarded_cells():
    notebooks = [nb for nb in sorted((ROOT / "notebooks").glob("*.ipynb")) if nb.name not in KNOWN_NOTEBOOK_IMPORTS]
    found = [f"{nb.name}: {source.splitlines()[0]}" for nb in notebooks for guarded, source in _plugin_cells(nb)
             if not guarded]
    assert not found, ("import imuchar_helpers.thesis only under ctx.plugin_part(\"thesis\", ...):\n  "
                       + "\n  ".join(found))
    missing = [name for name in KNOWN_NOTEBOOK_IMPORTS if not (ROOT / "notebooks" / name).is_file()]
    assert not missing, f"remove from KNOWN_NOTEBOOK_IMPORTS: {missing}"


# ---------------------------------------------------------------------------------------------------------------
# No import cycle, no private name across modules (issue 23)


def _modules(root: Path = ROOT) -> dict[str, Path]:
    """Every module of the package by its dotted name (a package by its ``__init__.py``)."""
    return {_module_name(path, root): path for path in sorted((root / "imuchar_helpers").rglob("*.py"))}


def _import_sites(path: Path, modules: dict[str, Path], root: Path = ROOT) -> list[tuple[str, int, str | None]]:
    """(imported module, line, imported name) for every import of the package in ``path``, at module level or inside
    a function; ``from X import y`` names the module ``X.y`` when that is a module (name None), else ``X`` and ``y``.
    """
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
    """Module -> {module it imports: the line of the first such import}, self-imports aside."""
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


def test_no_import_cycle_between_modules():
    """Module-level and function-level imports both count: a deferred import hides a cycle, it does not remove it."""
    graph = _import_graph()
    cycles = [f"{', '.join(component)}; e.g. {_one_cycle(graph, component)}" for component in _cycles(graph)]
    assert not cycles, (f"{len(cycles)} import cycle(s) (each module with the line of its import of the next); "
                        "move the shared code down so the imports form a DAG:\n  " + "\n  ".join(cycles))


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


# --------------------------------------------------------------------------- notebooks import only the chapters layer

#: The layer a notebook imports (besides IPython, the standard library and third-party packages); a cell under
#: ``if ctx.plugin_part("thesis", ...):`` may also import the plug-in and what its part needs.
NOTEBOOK_LAYER = "imuchar_helpers.chapters"


def _is_plugin_guard(test: ast.expr) -> bool:
    """Whether an ``if``'s test calls ``plugin_part("thesis", ...)`` (alone or within ``and``/``or``)."""
    for node in ast.walk(test):
        if isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant):
            name = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", "")
            if name == "plugin_part" and node.args[0].value == "thesis":
                return True
    return False


def _unguarded_imports(source: str) -> list[str]:
    """Each imuchar_helpers module a cell imports outside the chapters layer and outside the plug-in's guard."""
    tree = ast.parse(source)
    guarded = {id(node) for branch in ast.walk(tree) if isinstance(branch, ast.If) and _is_plugin_guard(branch.test)
               for statement in branch.body for node in ast.walk(statement)}
    found = []
    for node in ast.walk(tree):
        if id(node) in guarded:
            continue
        if isinstance(node, ast.Import):
            found += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module == "imuchar_helpers":
            found += [f"imuchar_helpers.{alias.name}" for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            found.append(node.module or "")
    return [name for name in found if (name == "imuchar_helpers" or name.startswith("imuchar_helpers."))
            and not (name == NOTEBOOK_LAYER or name.startswith(NOTEBOOK_LAYER + "."))]


def test_notebooks_import_only_the_chapters_layer():
    found = [f"{nb.name}, code cell {i + 1}: {module}" for nb in sorted((ROOT / "notebooks").glob("*.ipynb"))
             for i, source in enumerate(_code_cells(nb)) for module in _unguarded_imports(source)]
    assert not found, ("a notebook imports only imuchar_helpers.chapters (a figure is a chapter's show_... function); "
                       "the plug-in and what its part needs only under ctx.plugin_part(\"thesis\", ...):\n  "
                       + "\n  ".join(found))


def test_the_notebook_checker_catches_a_bad_cell():
    good = ("import json\nfrom IPython.display import display\n\nfrom imuchar_helpers.chapters import allan as ar\n"
            "from imuchar_helpers.chapters.context import open_chapter\nimport imuchar_helpers.chapters.fleet\n")
    assert _unguarded_imports(good) == []
    guarded = ('if gaxis is not None and ctx.plugin_part("thesis", "constant_dt"):\n'
               "    from imuchar_helpers.plotting.common import show\n"
               "    from imuchar_helpers.thesis import vibration\n")
    assert _unguarded_imports(guarded) == []
    # the hook called at the top level guards nothing: the imports of that cell are checked
    bad = ('from imuchar_helpers.chapters import static as st\nfrom imuchar_helpers.plotting.common import show\n'
           'ctx.plugin_part("thesis", "overview");\n')
    assert _unguarded_imports(bad) == ["imuchar_helpers.plotting.common"]
    elsewhere = ('if ctx.plugin_part("thesis", "table2"):\n    pass\nelse:\n    import imuchar_helpers.io.reading\n'
                 'if ctx.plugin_part("other", "x"):\n    from imuchar_helpers import analysis\n'
                 "for device in devices:\n    from imuchar_helpers.thesis.allan import thesis_table2\n")
    assert _unguarded_imports(elsewhere) == ["imuchar_helpers.io.reading", "imuchar_helpers.analysis",
                                             "imuchar_helpers.thesis.allan"]
