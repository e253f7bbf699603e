"""docs/ARCHITECTURE.md names only files, folders and names that exist (issue 16: a true map).

Every back-quoted token with a slash that looks like a path is checked:

* ``core/fit/flat.py``, ``core/fit/curved/`` — the file or folder exists;
* ``addon/materials.BUILDER_INFO``, ``cli/__init__.COMMANDS`` — the module exists and binds
  that name (at its top level or in one of its classes);
* ``operators/library_*.py``, ``tests/core/test_<area>*.py`` — the pattern (``<...>`` read as
  ``*``) matches at least one file.

A bare code file name (``arrays.py`` after ``core/heightmap/formats/text.py`` in the same table row)
is looked up in the folder of the last path named before it on that line. Paths that a command
writes (``build/``, ``dist/``, ``out/``) and paths outside the repository (``~/...``) are not
checked; neither is Blender's own ``blender_ext.py``. The other way round, every module of the
repository but the tests and the ``__init__.py`` files must be on the map: a row of its own, a
the row of a pattern (``| `operators/library_*.py` | ...``), or the row of a folder below a layer
(``| `core/fit/curved/` | ...``); a pattern in a recipe (``cli/<name>.py``) names no module.
"""

from __future__ import annotations

import argparse
import ast
import os
import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / "docs" / "ARCHITECTURE.md"
GENERATED = ("build/", "dist/", "out/", "~")
EXTERNAL = {"blender_ext.py"}
_CODE = re.compile(r"`([^`]+)`")
_PATHLIKE = re.compile(r"^[\w.*<>/-]+$")
#: Bare names checked: code (a bare ``batch.json`` or ``blender_assets.cats.txt`` is a file a command writes).
_SUFFIXES = (".py", ".sh")


def _bound_names(module: Path) -> set[str]:
    """Names a module binds at its top level or in its classes' bodies."""
    names: set[str] = set()
    tree = ast.parse(module.read_text(encoding="utf-8"))
    bodies = [tree.body] + [n.body for n in tree.body if isinstance(n, ast.ClassDef)]
    for node in (n for body in bodies for n in body):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names.update((a.asname or a.name).split(".")[0] for a in node.names)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names.update(t.id for t in targets if isinstance(t, ast.Name))
    return names


def problem(token: str, folder: Path | None) -> str | None:
    """Why ``token`` (a back-quoted path-like text) does not name something in the repository."""
    pattern = re.sub(r"<[^>]+>", "*", token)
    if "/" not in token:  # a bare file name: beside the last path on its line
        return None if list((folder or REPO).glob(pattern)) else f"{token} (looked in {folder or REPO})"
    if "*" in pattern:
        return None if list(REPO.glob(pattern)) else f"{token} (matches nothing)"
    if (REPO / token).exists():
        return None
    module, _, name = token.rpartition(".")
    for candidate in (REPO / f"{module}.py", REPO / module / "__init__.py"):
        if candidate.is_file():
            return None if name in _bound_names(candidate) else f"{token} ({candidate.name} has no {name})"
    return f"{token} (no such file)"


def tokens() -> list[tuple[int, str, Path | None]]:
    """(line number, token, folder of the last path before it on the line) for every path-like token."""
    return [(n, token, folder) for n, token, folder, _ in _tokens()]


def _tokens() -> list[tuple[int, str, Path | None, bool]]:
    """As :func:`tokens`, and whether the token heads a table row (``| `path` | ...``)."""
    found = []
    for number, line in enumerate(DOC.read_text(encoding="utf-8").splitlines(), 1):
        folder: Path | None = None
        head = line.startswith("| `") and line.index("`") + 1 or -1
        for match in _CODE.finditer(line):
            token = match.group(1).strip()
            if not _PATHLIKE.match(token) or token.startswith(GENERATED) or token in EXTERNAL:
                continue
            if "/" in token:
                found.append((number, token, None, match.start(1) == head))
                path = REPO / token.split("*")[0]
                folder = path if token.endswith("/") else path.parent
            elif token.endswith(_SUFFIXES) and not token.startswith("."):  # not an extension such as `.py`
                found.append((number, token, folder, False))
    return found


def _is_named(rel: str, named: list[tuple[str, Path | None, bool]]) -> bool:
    for token, folder, row_head in named:
        pattern = re.sub(r"<[^>]+>", "*", token)
        if "/" not in token:
            if (folder or REPO) / token == REPO / rel:
                return True
        elif rel == token:
            return True
        elif row_head and token.endswith("/") and token.count("/") >= 2 and rel.startswith(token):
            return True  # a row for core/fit/curved/ stands for its modules; core/ does not
        elif row_head and "*" in pattern and Path(rel).match(pattern):
            return True  # a row for operators/library_*.py; a recipe's cli/<name>.py names none
    return False


def unnamed_modules() -> list[str]:
    """Modules of the repository (tests and __init__.py files aside) that ARCHITECTURE.md does not name."""
    named = [(token, folder, row_head) for _, token, folder, row_head in _tokens()]
    rels = []
    for dirpath, dirnames, filenames in os.walk(REPO):
        dirnames[:] = [d for d in dirnames if not d.startswith(".") and d not in ("tests", "build", "dist")]
        rels += [(Path(dirpath) / f).relative_to(REPO).as_posix() for f in filenames if f.endswith(".py")]
    return sorted(rel for rel in rels
                  if not (rel.endswith("/__init__.py") or _is_named(rel, named)))


def test_every_module_is_on_the_map() -> None:
    assert unnamed_modules() == [], "add a row for these to docs/ARCHITECTURE.md"


def test_the_model_recipe_holds_for_the_cli() -> None:
    """The recipe "A microfacet model": the CLI's --model choices are written out (importing the
    fit would slow every command), so this is where a new lobe is noticed."""
    from urushi.cli import fit_flat
    from urushi.core.fit.model import MODELS

    parser = argparse.ArgumentParser()
    fit_flat.add_arguments(parser)
    (choices,) = [a.choices for a in parser._actions if a.dest == "model"]
    assert tuple(choices) == MODELS


def test_every_path_in_architecture_md_exists() -> None:
    bad = [f"line {n}: {why}" for n, token, folder in tokens() if (why := problem(token, folder))]
    assert bad == []


def test_the_check_sees_paths_names_and_patterns() -> None:
    assert len(tokens()) > 100  # the map names most files
    assert problem("core/fit/flat.py", None) is None
    assert problem("core/fit/curved/", None) is None
    assert problem("core/calibration/regression.fit", None) is None
    assert problem("core/calibration/regression.no_such_name", None) is not None
    assert problem("core/no_such_module.py", None) is not None
    assert problem("operators/library_*.py", None) is None
    assert problem("tests/core/test_<area>_nothing_like_this*.py", None) is not None
    assert problem("text.py", REPO / "core" / "heightmap" / "formats") is None
    assert problem("text.py", REPO / "core") is not None
    named = [("core/fit/curved/", None, True), ("operators/library_*.py", None, True), ("text.py", REPO / "core", False)]
    assert _is_named("core/fit/curved/search.py", named) and _is_named("operators/library_import.py", named)
    assert _is_named("core/text.py", named) and not _is_named("core/fit/flat.py", named)
    assert not _is_named("core/fit/flat.py", [("core/", None, True)])  # a layer's folder names no module
    assert not _is_named("core/fit/curved/search.py", [("core/fit/curved/", None, False)])  # only a row's own folder
    assert not _is_named("cli/maps.py", [("cli/<name>.py", None, False)])  # a recipe's pattern names no module
