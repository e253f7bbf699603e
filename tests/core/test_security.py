"""Security rules of issue 11, checked on the source of everything the extension ships.

No pickle (nor marshal/shelve), no eval/exec/compile, no shell (``shell=True``, ``os.system``,
``os.popen``, ``os.exec*``, ``os.spawn*``), ``numpy.load`` only with ``allow_pickle=False``, ZIP members
never extracted to disk, XML parsed only where DOCTYPE/entities are refused, nothing imports a
network module, and the manifest asks for file access only. The hostile-file behaviour itself
(path traversal, zip bomb, entity expansion) is in test_bad_inputs.py.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
#: Folders the extension does not ship (blender_manifest.toml [build] paths_exclude_pattern).
NOT_SHIPPED = {"tests", "docs", "benchmarks", "tools", "requirements", "dist", "out", "build"}
FORBIDDEN_MODULES = {"pickle", "cPickle", "_pickle", "marshal", "shelve", "dill", "cloudpickle",
                     "socket", "ssl", "urllib", "urllib2", "urllib3", "http", "requests", "httpx", "aiohttp",
                     "ftplib", "smtplib", "poplib", "imaplib", "telnetlib", "xmlrpc", "webbrowser"}
FORBIDDEN_BUILTINS = {"eval", "exec", "compile", "__import__"}
FORBIDDEN_OS = {"system", "popen", "execv", "execve", "execl", "execle", "execlp", "execlpe", "execvp", "execvpe",
                "spawnl", "spawnle", "spawnlp", "spawnlpe", "spawnv", "spawnve", "spawnvp", "spawnvpe", "startfile"}
#: The only modules that parse XML; each refuses DOCTYPE and entity declarations before parsing.
XML_PARSERS = {"core/heightmap/x3p.py"}


def shipped_sources() -> list[Path]:
    files = []
    for path in sorted(REPO.rglob("*.py")):
        rel = path.relative_to(REPO)
        top = rel.parts[0]
        if top in NOT_SHIPPED or top.startswith(".") or "__pycache__" in rel.parts:
            continue
        files.append(path)
    return files


SOURCES = shipped_sources()
TREES = {p.relative_to(REPO).as_posix(): ast.parse(p.read_text(encoding="utf-8"), filename=str(p)) for p in SOURCES}


def _dotted(node: ast.AST) -> str:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return f"{_dotted(node.value)}.{node.attr}"
    return ""


def findings(check) -> list[str]:
    out = []
    for rel, tree in TREES.items():
        for node in ast.walk(tree):
            problem = check(node)
            if problem:
                out.append(f"{rel}:{getattr(node, 'lineno', '?')}: {problem}")
    return out


def test_the_scan_sees_the_package() -> None:
    names = set(TREES)
    assert {"__init__.py", "core/heightmap/x3p.py", "cli/_runner.py", "operators/__init__.py"} <= names
    assert not any(n.startswith(("tests/", "tools/")) for n in names) and len(names) > 50


def test_no_pickle_and_no_network_modules() -> None:
    def check(node):
        if isinstance(node, ast.Import):
            bad = [a.name for a in node.names if a.name.split(".")[0] in FORBIDDEN_MODULES]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            bad = [node.module] if node.module.split(".")[0] in FORBIDDEN_MODULES else []
        else:
            return None
        return f"imports {', '.join(bad)}" if bad else None

    assert findings(check) == []


def test_no_eval_exec_or_shell() -> None:
    def check(node):
        if not isinstance(node, ast.Call):
            return None
        name = _dotted(node.func)
        if isinstance(node.func, ast.Name) and name in FORBIDDEN_BUILTINS:
            return f"calls {name}()"
        if name.startswith("os.") and name[3:] in FORBIDDEN_OS:
            return f"calls {name}()"
        for kw in node.keywords:
            if kw.arg == "shell" and not (isinstance(kw.value, ast.Constant) and kw.value.value is False):
                return f"{name}(shell=...)"
        return None

    assert findings(check) == []


def test_numpy_load_never_allows_pickle() -> None:
    def check(node):
        if isinstance(node, ast.Call) and _dotted(node.func) in ("np.load", "numpy.load"):
            flag = next((kw.value for kw in node.keywords if kw.arg == "allow_pickle"), None)
            if not (isinstance(flag, ast.Constant) and flag.value is False):
                return "numpy.load without allow_pickle=False"
        return None

    assert findings(check) == []


def test_zip_members_are_never_extracted_to_disk() -> None:
    def check(node):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr in (
                "extract", "extractall"):
            return f"{ast.unparse(node.func)}() writes archive members to disk"
        if isinstance(node, ast.Call) and _dotted(node.func) in ("shutil.unpack_archive", "tarfile.open"):
            return f"{_dotted(node.func)}()"
        return None

    assert findings(check) == []


def test_xml_is_parsed_only_where_doctype_is_refused() -> None:
    parsers = set()
    for rel, tree in TREES.items():
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                mods = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                if any(m.startswith(("xml.", "lxml", "defusedxml")) or m == "xml" for m in mods):
                    parsers.add(rel)
    assert parsers <= XML_PARSERS, f"new XML parsers must refuse DOCTYPE/entities first: {parsers - XML_PARSERS}"


#: main.xml declaring a DOCTYPE or entities (internal, external, nested expansion): x3p never needs one.
HOSTILE_MAIN_XML = {
    "internal entity": b'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY e "x">]><r>&e;</r>',
    "external entity": b'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY e SYSTEM "file:///etc/passwd">]><r>&e;</r>',
    "entity expansion": b'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;">'
                        b']><r>&b;&b;&b;</r>',
    "DOCTYPE in lower case": b'<?xml version="1.0"?><!doctype r [<!Entity e "x">]><r>&e;</r>',
}
#: The refusal names the DOCTYPE, or (lower-case keywords are not XML) the damaged XML.
REFUSAL = "DOCTYPE|not valid XML"


@pytest.mark.parametrize("case", sorted(HOSTILE_MAIN_XML))
def test_every_xml_parser_refuses_doctype_and_entities(tmp_path, case) -> None:
    # Behaviour, not a substring of the source: the one XML parser (XML_PARSERS) is given each
    # hostile main.xml inside an otherwise plain x3p archive and must refuse it by name.
    import zipfile

    from urushi.core.heightmap import x3p
    from urushi.core.util.errors import UrushiInputError

    assert XML_PARSERS == {"core/heightmap/x3p.py"}  # a new parser needs its own case here
    path = tmp_path / "hostile.x3p"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("main.xml", HOSTILE_MAIN_XML[case])
    with pytest.raises(UrushiInputError, match=REFUSAL):
        x3p.read(path)


def test_manifest_asks_for_file_access_only() -> None:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - both environments are 3.11+
        pytest.fail("Python 3.11+ is required (tomllib)")
    manifest = tomllib.loads((REPO / "blender_manifest.toml").read_text(encoding="utf-8"))
    assert set(manifest.get("permissions", {})) == {"files"}, manifest.get("permissions")
    assert manifest["permissions"]["files"].strip()  # Blender shows the reason to the user
