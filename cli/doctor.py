"""``urushi doctor``: which Python, Blender and dependencies Urushi runs on, and what is missing."""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Any

NAME = "doctor"
HELP = "list the versions of Python, Blender and every dependency, and which are importable"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--no-blender", action="store_true",
                        help="do not try to import bpy (faster outside Blender)")


def blender_report(try_import: bool = True) -> dict[str, Any]:
    """Blender's version when running inside Blender or with the bpy module available."""
    bpy = sys.modules.get("bpy")
    if bpy is None and try_import:
        try:
            bpy = importlib.import_module("bpy")
        except ImportError as exc:
            return {"available": False, "version": None, "error": str(exc)}
    if bpy is None:
        return {"available": False, "version": None}
    return {"available": True, "version": bpy.app.version_string,
            "binary": bpy.app.binary_path or None, "as_module": not bpy.app.binary_path,
            "background": bool(bpy.app.background)}


def run(args: argparse.Namespace, ctx: Any) -> dict[str, Any]:
    """Versions and importability of everything Urushi uses; ``ok`` is false if a required one is missing."""
    from ..core.version import __version__
    from ..core.util import environment

    # bpy first: inside Blender, OpenImageIO must come from Blender (core.util.oiio).
    blender = blender_report(try_import=not args.no_blender)
    deps = environment.dependency_report()
    required = ("numpy", "scipy", "OpenImageIO", "rawpy", "colour")
    missing = [name for name in required if not deps[name]["importable"]]
    for name in missing:
        ctx.warn(f"{name} is not importable: {deps[name].get('error')}")
    return {"ok": not missing, "urushi": __version__, "python": environment.python_report(),
            "blender": blender, "dependencies": deps, "missing": missing}
