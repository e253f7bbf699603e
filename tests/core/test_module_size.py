"""No module over 450 lines and no function over 80 lines (issue 16: rooms a newcomer can read).

Every ``*.py`` of the repository counts (the package, cli/, tools/, benchmarks/), except tests/,
virtual environments, build/ and dist/. What is measured:

* a **module**: its lines, less the lines of top-level declarative tables (an assignment whose
  value is a dict, list, tuple or set display, such as ``_PRESETS = (...)``);
* a **function** (or method): its lines from ``def`` to its last line, less its docstring (the
  NumPy docstrings with units and examples are documentation, not code to read through).
  A function whose body is a single ``return`` of a dict, list, tuple or set display is a
  declarative table and is exempt.

``ALLOWED`` names what other engineers are still splitting this session, each with its issue;
an entry that is no longer needed fails the test too, so that it is removed when the split lands.
"""

from __future__ import annotations

import ast
import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
MAX_MODULE_LINES = 450
MAX_FUNCTION_LINES = 80
SKIP_TOP = {"tests", "build", "dist"}
DISPLAYS = (ast.Dict, ast.List, ast.Tuple, ast.Set)

#: "path" (a module) or "path:function" → why it may be over the limit for now.
ALLOWED: dict[str, str] = {
}


def _sources() -> list[Path]:
    """The measured files; hidden folders (.venv, .venv-42, .git) are never walked into."""
    found = []
    for dirpath, dirnames, filenames in os.walk(REPO):
        top = Path(dirpath) == REPO
        dirnames[:] = [d for d in dirnames if not d.startswith(".") and not (top and d in SKIP_TOP)]
        found += [Path(dirpath) / name for name in filenames if name.endswith(".py")]
    return sorted(found)


def _docstring_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    first = node.body[0]
    if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
        return first.end_lineno - first.lineno + 1
    return 0


def is_table(node: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    """A function whose code is one ``return`` of a literal container display."""
    code = node.body[1:] if _docstring_lines(node) else node.body
    return len(code) == 1 and isinstance(code[0], ast.Return) and isinstance(code[0].value, DISPLAYS)


def function_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Lines from ``def`` to the function's end, less its docstring; 0 for a declarative table."""
    return 0 if is_table(node) else node.end_lineno - node.lineno + 1 - _docstring_lines(node)


def module_lines(tree: ast.Module, text: str) -> int:
    """The module's lines, less its top-level declarative tables."""
    tables = sum(s.end_lineno - s.lineno + 1 for s in tree.body
                 if isinstance(s, (ast.Assign, ast.AnnAssign)) and isinstance(s.value, DISPLAYS))
    return len(text.splitlines()) - tables


def oversized() -> dict[str, int]:
    """Every module and function over its limit: ``{"path" or "path:function": lines}``."""
    found: dict[str, int] = {}
    for path in _sources():
        rel = path.relative_to(REPO).as_posix()
        text = path.read_text(encoding="utf-8")
        tree = ast.parse(text)
        if (n := module_lines(tree, text)) > MAX_MODULE_LINES:
            found[rel] = n
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                if (n := function_lines(node)) > MAX_FUNCTION_LINES:
                    found[f"{rel}:{node.name}"] = n
    return found


def test_no_module_or_function_is_over_its_limit() -> None:
    over = {key: n for key, n in oversized().items() if key not in ALLOWED}
    assert over == {}, (f"over {MAX_MODULE_LINES} lines per module or {MAX_FUNCTION_LINES} per function "
                        f"(split it by job): {over}")


def test_every_allowance_is_still_needed() -> None:
    assert sorted(set(ALLOWED) - set(oversized())) == [], "remove these from ALLOWED: they are within the limits now"


def test_the_measure_sees_code_and_exempts_tables() -> None:
    long_body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    doc = '    """' + "\n" * 30 + '    """'
    code = ast.parse(f"def f():\n{doc}\n{long_body}\n")
    assert function_lines(code.body[0]) == MAX_FUNCTION_LINES + 1  # the docstring does not count
    table = ast.parse("def t():\n    return {\n" + "".join(f"        {i}: {i},\n" for i in range(100)) + "    }\n")
    assert is_table(table.body[0]) and function_lines(table.body[0]) == 0
    text = "A = [\n" + "    1,\n" * 500 + "]\nb = 1\n"
    assert module_lines(ast.parse(text), text) == 1
    assert "tests/core/test_module_size.py" not in {p.relative_to(REPO).as_posix() for p in _sources()}
