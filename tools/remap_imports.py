"""Rewrite imports after modules move (used for the issue-16 regroup of ``core/``).

Usage: python tools/remap_imports.py [--move] FILE_OR_DIR...

With ``--move`` the files of :data:`MOVES` are first moved with ``git mv``. Then every given
Python file's imports that name a moved module are rewritten to its new place, keeping the
file's style (relative imports stay relative, absolute ones absolute). Files that were moved
have their relative imports resolved from their *old* place on that first run; later runs
(without ``--move``, e.g. on files merged from a branch) resolve them from where they are.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# old dotted module (below ``urushi``) -> new dotted module
MOVES: dict[str, str] = {
    "core.atomic": "core.util.atomic",
    "core.errors": "core.util.errors",
    "core.jsonfile": "core.util.jsonfile",
    "core.limits": "core.util.limits",
    "core.oiio": "core.util.oiio",
    "core.progress": "core.util.progress",
    "core.results": "core.util.results",
    "core.environment": "core.util.environment",
    "core.report": "core.util.report",
    "core.microfacet": "core.optics.microfacet",
    "core.ggx_match": "core.optics.ggx_match",
    "core.spectra": "core.optics.spectra",
    "core.capture": "core.capture.description",
    "core.geometry": "core.capture.geometry",
    "core.simulation_plan": "core.capture.simulation_plan",
    "core.mesh_io": "core.capture.mesh_io",
    "core.regression": "core.calibration.regression",
    "core.library": "core.calibration.library",
    "core.plots_calibration": "core.calibration.plots",
    "core.profile": "core.fit.profile",
    "core.curved": "core.fit.curved",
    "addon.cli": "cli",
    "addon.registration": "registration",
}
PACKAGE_MOVES = {"addon.cli"}  # whole packages (their submodules move with them)


def module_of(path: Path) -> str:
    rel = path.resolve().relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def is_package(path: Path) -> bool:
    return path.name == "__init__.py"


def new_name(mod: str) -> str:
    """``mod`` (below urushi) after the moves."""
    for old in sorted(MOVES, key=len, reverse=True):
        if mod == old or (old in PACKAGE_MOVES and mod.startswith(old + ".")):
            return MOVES[old] + mod[len(old):]
    return mod


def old_name_of_file(mod: str) -> str:
    """The module a (possibly moved) file was before the moves."""
    for old, new in MOVES.items():
        if mod == new or (old in PACKAGE_MOVES and mod.startswith(new + ".")):
            return old + mod[len(new):]
    return mod


def resolve(level: int, module: str | None, file_mod: str, pkg: bool) -> str:
    base = file_mod.split(".") if file_mod else []
    if not pkg:
        base = base[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join(base + ([module] if module else []))


def relative(target: str, file_mod: str, pkg: bool) -> tuple[int, str]:
    base = file_mod.split(".") if file_mod else []
    if not pkg:
        base = base[:-1]
    t = target.split(".") if target else []
    common = 0
    while common < len(base) and common < len(t) and base[common] == t[common]:
        common += 1
    level = len(base) - common + 1
    return level, ".".join(t[common:])


def strip_urushi(mod: str) -> str | None:
    if mod == "urushi":
        return ""
    if mod.startswith("urushi."):
        return mod[len("urushi."):]
    return None


def render_from(level: int, module: str, names: list[tuple[str, str | None]]) -> str:
    src = "." * level + module
    parts = [n if a is None else f"{n} as {a}" for n, a in names]
    return f"from {src} import {', '.join(parts)}"


def rewrite(path: Path) -> bool:
    text = path.read_text()
    try:
        tree = ast.parse(text)
    except SyntaxError:
        return False
    in_pkg = path.resolve().is_relative_to(ROOT) and not any(
        p in ("tests", "benchmarks", "tools") for p in path.resolve().relative_to(ROOT).parts[:1])
    file_mod_new = module_of(path) if in_pkg else ""
    file_mod_old = (old_name_of_file(file_mod_new) if JUST_MOVED else file_mod_new) if in_pkg else ""
    pkg = is_package(path)
    lines = text.splitlines(keepends=True)
    edits: list[tuple[int, int, int, int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                if not in_pkg:
                    continue
                target_old = resolve(node.level, node.module, file_mod_old, pkg)
                style_rel = True
            else:
                t = strip_urushi(node.module or "")
                if t is None:
                    continue
                target_old = t
                style_rel = False
            groups: dict[str, list[tuple[str, str | None]]] = {}
            for alias in node.names:
                full = f"{target_old}.{alias.name}" if target_old else alias.name
                nfull = new_name(full)
                if nfull != full and full in MOVES:  # a moved module imported by name
                    parent, _, leaf = nfull.rpartition(".")
                    asname = alias.asname or (alias.name if leaf != alias.name else None)
                    groups.setdefault(parent, []).append((leaf, asname))
                else:
                    groups.setdefault(new_name(target_old), []).append((alias.name, alias.asname))
            out = []
            for parent, names in groups.items():
                if style_rel:
                    lvl, mod = relative(parent, file_mod_new, pkg)
                    out.append(render_from(lvl, mod, names))
                else:
                    out.append(render_from(0, "urushi" + ("." + parent if parent else ""), names))
            old_src = ast.get_source_segment(text, node)
            new_src = ("\n" + " " * node.col_offset).join(out)
            if " ".join(old_src.split()) != " ".join(new_src.split()):
                edits.append((node.lineno, node.col_offset, node.end_lineno, node.end_col_offset,
                              new_src))
        elif isinstance(node, ast.Import):
            changed = False
            parts = []
            for alias in node.names:
                t = strip_urushi(alias.name)
                if t is None:
                    parts.append(alias.name if alias.asname is None else f"{alias.name} as {alias.asname}")
                    continue
                n = new_name(t)
                changed |= n != t
                name = "urushi" + ("." + n if n else "")
                parts.append(name if alias.asname is None else f"{name} as {alias.asname}")
            if changed:
                edits.append((node.lineno, node.col_offset, node.end_lineno, node.end_col_offset,
                              "import " + ", ".join(parts)))
    if not edits:
        return False
    for l0, c0, l1, c1, new in sorted(edits, reverse=True):
        head = lines[l0 - 1][:c0]
        tail = lines[l1 - 1][c1:]
        lines[l0 - 1:l1] = [head + new + tail]
    path.write_text("".join(lines))
    return True


def do_moves() -> None:
    for old, new in MOVES.items():
        src = ROOT / (old.replace(".", "/") + ("" if old in PACKAGE_MOVES else ".py"))
        dst = ROOT / (new.replace(".", "/") + ("" if old in PACKAGE_MOVES else ".py"))
        if not src.exists():
            continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run(["git", "mv", str(src), str(dst)], check=True, cwd=ROOT)


JUST_MOVED = False  # resolve relative imports from a moved file's old place (first run only)


def main(argv: list[str]) -> int:
    global JUST_MOVED
    if argv and argv[0] == "--move":
        do_moves()
        JUST_MOVED = True
        argv = argv[1:]
    files: list[Path] = []
    for a in argv or [str(ROOT)]:
        p = Path(a)
        files += [p] if p.is_file() else [f for f in p.rglob("*.py")
                                          if not any(s.startswith(".venv") or s == ".git" for s in f.parts)]
    n = sum(rewrite(f) for f in files)
    print(f"remap_imports: rewrote {n} of {len(files)} files")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
