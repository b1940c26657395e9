"""The import rule of ARCHITECTURE.md, checked on every module's imports (top-level and inside functions) with ast."""

from __future__ import annotations

import ast
from pathlib import Path

from conftest import ROOT

PACKAGE = ROOT / "imuchar_helpers"
FOUNDATION = {"errors", "units", "metrics", "progress", "terms"}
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
