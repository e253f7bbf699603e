"""``urushi version``: the version of Urushi (and of Blender when inside it)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

NAME = "version"
HELP = "print Urushi's version"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No options besides ``--json``."""


def run(args: argparse.Namespace, ctx: Any) -> dict[str, Any]:
    """Return ``{"urushi": ..., "python": ..., "blender": ...}``."""
    from ..core.version import __version__
    import platform

    bpy = sys.modules.get("bpy")
    return {"urushi": __version__, "python": platform.python_version(),
            "blender": bpy.app.version_string if bpy is not None else None}
