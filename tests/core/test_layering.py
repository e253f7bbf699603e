"""core/ must never need bpy: import every module of it where `import bpy` fails."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

BLOCK_BPY_AND_IMPORT_ALL = r"""
import importlib, pkgutil, sys

class BlockBlender:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("bpy", "mathutils", "bmesh", "gpu", "bpy_extras"):
            raise ImportError(f"blocked for the layering test: {name}")
        return None

sys.meta_path.insert(0, BlockBlender())
import urushi.core as core
names = [m.name for m in pkgutil.walk_packages(core.__path__, "urushi.core.")]
for name in names:
    importlib.import_module(name)
leaked = sorted(n for n in sys.modules if n.split(".")[0] in ("bpy", "mathutils", "bmesh"))
assert not leaked, leaked
print(len(names))
"""


def test_every_core_module_imports_without_bpy() -> None:
    done = subprocess.run([sys.executable, "-c", BLOCK_BPY_AND_IMPORT_ALL], cwd="/",
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert int(done.stdout.strip()) >= len(list((REPO / "core").glob("*.py"))) - 1


def test_no_core_source_mentions_a_bpy_import() -> None:
    offenders = [str(p.relative_to(REPO)) for p in (REPO / "core").rglob("*.py")
                 if any(line.lstrip().startswith(("import bpy", "from bpy", "import mathutils"))
                        for line in p.read_text(encoding="utf-8").splitlines())]
    assert offenders == []


def test_package_root_does_not_import_blender_modules_at_import_time() -> None:
    code = "import sys, urushi, urushi.cli; print('bpy' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], cwd="/", capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "False"


def test_package_uses_only_relative_imports_of_itself() -> None:
    """Installed, the package is `bl_ext.<repo>.urushi`: an absolute `urushi` import would break."""
    import ast

    offenders = []
    for p in REPO.rglob("*.py"):
        rel = p.relative_to(REPO)
        if rel.parts[0] in ("tests", "benchmarks", "tools", ".venv", ".venv-42", "build", "dist"):
            continue
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else [])
            if any(n == "urushi" or n.startswith("urushi.") for n in names):
                offenders.append(f"{rel}:{node.lineno}")
    assert offenders == []


# Layers, lowest first. A module may import its own layer and the layers below it; the
# root (the extension entry point, registration, ``python -m urushi``) wires them all.
LAYER_RANK = {"core": 0, "addon": 1, "operators": 2, "panels": 2, "cli": 2}
ROOT_MODULES = {"__init__", "__main__", "registration"}


def _layer_of(module: str) -> str:
    head = module.split(".")[0] if module else "__init__"
    return head if head in LAYER_RANK else "root"


def _imports_of(path: Path) -> list[tuple[int, str]]:
    """(line, module below ``urushi``) of every relative import in ``path``, lazy ones included."""
    import ast

    rel = path.relative_to(REPO).with_suffix("")
    here = list(rel.parts[:-1])  # the package the module is in
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = here[: len(here) - (node.level - 1)]
            target = ".".join(base + ([node.module] if node.module else []))
            if target:
                out.append((node.lineno, target))
            else:  # `from .. import operators`: the names are the modules (dunders are attributes)
                out += [(node.lineno, a.name) for a in node.names if not a.name.startswith("__")]
    return out


def test_imports_run_only_down_the_layers() -> None:
    """core → nothing above it; addon → core; operators, panels, cli → addon and core; the root
    wires them. docs/ARCHITECTURE.md draws the same picture."""
    offenders = []
    for p in REPO.rglob("*.py"):
        rel = p.relative_to(REPO)
        if rel.parts[0] in ("tests", "benchmarks", "tools", "build", "dist") or rel.parts[0].startswith(".venv"):
            continue
        src = _layer_of(".".join(rel.with_suffix("").parts))
        if src == "root":
            continue
        for line, target in _imports_of(p):
            dst = _layer_of(target)
            if dst == "root" or (dst != src and LAYER_RANK[dst] >= LAYER_RANK[src]):
                offenders.append(f"{rel}:{line} ({src}) imports {target or 'urushi'} ({dst})")
    assert offenders == []


def test_only_demo_and_campaign_put_the_stages_together() -> None:
    """Inside core, the stages (heightmap, hdr, fit, calibration, ...) never import the demo or
    the campaign runner, which are built from them (docs/ARCHITECTURE.md, "Core, by stage")."""
    top = ("core.demo", "core.campaign")
    offenders = []
    for p in (REPO / "core").rglob("*.py"):
        rel = p.relative_to(REPO)
        if ".".join(rel.parts[:2]) in top:
            continue
        offenders += [f"{rel}:{line} imports {target}" for line, target in _imports_of(p)
                      if target.startswith(top)]
    assert offenders == []
    # the check sees such an import: the demo's own modules import core.demo
    assert any(t.startswith("core.demo") for _, t in _imports_of(REPO / "core" / "demo" / "pipeline.py"))
