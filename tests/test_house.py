"""The house's limits (ARCHITECTURE.md): no module over 500 lines, no function over 60 lines of code.

Split by role, not by size; these limits only say when a module or a function has likely taken on a second role.
Lines of code leave out a function's docstring, blank lines and comment lines. There are no exceptions.
"""

from __future__ import annotations

import ast
from pathlib import Path

from conftest import ROOT

PACKAGE = ROOT / "imuchar_helpers"
MAX_MODULE_LINES = 500
MAX_FUNCTION_CODE_LINES = 60


def code_lines(node: ast.AST, lines: list[str]) -> int:
    """Lines of code of a function: its docstring, blank lines and comment lines aside."""
    body = node.body
    docstring: set[int] = set()
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
            and isinstance(body[0].value.value, str):
        docstring = set(range(body[0].lineno, body[0].end_lineno + 1))
    return sum(1 for i in range(node.lineno, node.end_lineno + 1)
               if i not in docstring and lines[i - 1].strip() and not lines[i - 1].strip().startswith("#"))


def oversized(root: Path = PACKAGE) -> list[str]:
    """Every module over :data:`MAX_MODULE_LINES` and every function over :data:`MAX_FUNCTION_CODE_LINES`."""
    out = []
    for path in sorted(root.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        lines = text.splitlines()
        where = path.relative_to(root.parent)
        if len(lines) > MAX_MODULE_LINES:
            out.append(f"{where}: {len(lines)} lines (at most {MAX_MODULE_LINES}); split it by role")
        for node in ast.walk(ast.parse(text, filename=str(path))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = code_lines(node, lines)
                if n > MAX_FUNCTION_CODE_LINES:
                    out.append(f"{where}:{node.lineno} {node.name}: {n} lines of code (at most "
                               f"{MAX_FUNCTION_CODE_LINES}); split it into its steps")
    return out


def test_no_module_or_function_is_over_the_limits():
    found = oversized()
    assert not found, "over the house's limits:\n  " + "\n  ".join(found)


def test_the_limits_count_code_not_docstrings_or_comments(tmp_path):
    package = tmp_path / "imuchar_helpers"
    package.mkdir()
    documented = '    """' + "\n".join(["doc"] * 80) + '"""\n' + "    # a note\n\n" * 30 + "    return 1\n"
    (package / "small.py").write_text("def documented():\n" + documented)
    (package / "long.py").write_text("def long():\n" + "    x = 1\n" * 61 + "\n" * 440)
    found = oversized(package)
    assert len(found) == 2 and "long.py: 502 lines" in found[0] and "long.py:1 long: 62 lines of code" in found[1]
