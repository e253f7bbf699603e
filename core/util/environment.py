"""What Urushi runs on: versions of Python and every dependency (``urushi doctor``).

Blender's own version is reported by ``cli.doctor``: core never touches bpy.
"""

from __future__ import annotations

import importlib
import platform
import sys
from typing import Any

#: Import name → distribution name, in the order ``doctor`` lists them.
DEPENDENCIES: tuple[tuple[str, str], ...] = (
    ("numpy", "numpy"),
    ("scipy", "scipy"),
    ("OpenImageIO", "OpenImageIO"),
    ("rawpy", "rawpy"),
    ("colour", "colour-science"),
    ("exifread", "exifread"),
    ("matplotlib", "matplotlib"),
)


def _module_version(module: Any) -> str | None:
    for attr in ("__version__", "VERSION_STRING", "version"):
        value = getattr(module, attr, None)
        if isinstance(value, str):
            return value
    return None


def dependency_report() -> dict[str, dict[str, Any]]:
    """For each dependency: whether it imports, its version, and where it was loaded from."""
    from . import oiio

    report: dict[str, dict[str, Any]] = {}
    for import_name, dist in DEPENDENCIES:
        entry: dict[str, Any] = {"distribution": dist}
        try:
            module = oiio.openimageio() if import_name == "OpenImageIO" else importlib.import_module(import_name)
        except Exception as exc:  # any failure to import is what doctor must report
            entry.update(importable=False, version=None, error=f"{type(exc).__name__}: {exc}")
        else:
            entry.update(importable=True, version=_module_version(module),
                         path=getattr(module, "__file__", None))
            if import_name == "OpenImageIO":
                entry["source"] = oiio.openimageio_source()
        report[import_name] = entry
    return report


def python_report() -> dict[str, Any]:
    """The running interpreter."""
    return {"version": platform.python_version(), "executable": sys.executable,
            "implementation": platform.python_implementation(), "platform": platform.platform()}
