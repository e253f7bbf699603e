"""One place that decides which OpenImageIO Urushi uses.

Inside Blender (the executable or the ``bpy`` module, 4.4+) Blender ships its own
OpenImageIO; ``bpy.utils.expose_bundled_modules()`` puts it on ``sys.path``. Loading a
second copy from a wheel next to Blender's would mix two builds of the same C++ library
in one process, so when Blender is already loaded we take Blender's. Elsewhere (plain
Python, Blender 4.2/4.3 which do not expose it) the ``OpenImageIO`` wheel is used.

``core`` never imports bpy: we only look at ``sys.modules`` to see whether the host
process has loaded it.
"""

from __future__ import annotations

import sys
from pathlib import Path
from types import ModuleType

from .errors import UrushiDependencyError

_SOURCE: str | None = None


def openimageio() -> ModuleType:
    """Return the OpenImageIO module, preferring Blender's bundled copy inside Blender.

    Raises
    ------
    UrushiDependencyError
        When no OpenImageIO can be imported.
    """
    global _SOURCE
    added_by_blender: set[str] = set()
    if "OpenImageIO" not in sys.modules:
        bpy = sys.modules.get("bpy")
        expose = getattr(getattr(bpy, "utils", None), "expose_bundled_modules", None)
        if expose is not None:
            before = set(sys.path)
            expose()
            added_by_blender = set(sys.path) - before
    try:
        import OpenImageIO  # noqa: PLC0415  (deliberately lazy: see module docstring)
    except ImportError as exc:
        raise UrushiDependencyError(
            "OpenImageIO is not importable; install it with `pip install OpenImageIO` "
            "(inside Blender 4.4+ it is bundled)") from exc
    if _SOURCE is None:
        module_file = Path(OpenImageIO.__file__).resolve()
        # A package (OpenImageIO/__init__.py) sits one folder below site-packages; Debian
        # ships a single extension module (OpenImageIO.cpython-314-….so) directly in it.
        site = module_file.parent.parent if module_file.stem == "__init__" else module_file.parent
        _SOURCE = _classify(site, added_by_blender)
    return OpenImageIO


def _classify(site: Path, added_by_blender: set[str]) -> str:
    if any(site == Path(p).resolve() for p in added_by_blender):
        return "blender-bundled"
    if site.name == "dist-packages":  # Debian/Ubuntu's python3-openimageio
        return "system"
    return "wheel"


def openimageio_source() -> str:
    """``"blender-bundled"``, ``"system"`` or ``"wheel"``: which OpenImageIO was loaded."""
    openimageio()
    return _SOURCE or "wheel"


def error_text(source: object) -> str:
    """``source.geterror()`` (an ImageInput/ImageOutput, or the module) as one line of text.

    Some OpenImageIO builds raise ``UnicodeDecodeError`` on a message quoting non-UTF-8 bytes of
    the file, and messages may span lines; neither may reach the user as a traceback or a second
    stderr line. Non-UTF-8 bytes become U+FFFD.

    Examples
    --------
    >>> class Failing:
    ...     def geterror(self):
    ...         raise UnicodeDecodeError("utf-8", b"\\xff", 0, 1, "invalid start byte")
    >>> error_text(Failing())
    'its message is not readable text'
    """
    try:
        text = str(source.geterror())  # type: ignore[attr-defined]
    except Exception:  # noqa: BLE001 (whatever the binding raises, the file is what is wrong)
        return "its message is not readable text"
    text = text.encode("utf-8", "surrogateescape").decode("utf-8", "replace")
    return " ".join(text.split()) or "no reason given"
