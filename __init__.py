"""Urushi: measured gloss for Blender.

Roughness R from laser height maps, Beckmann m from HDR photographs, the calibration
between them, measured materials and capture scenes (Tominaga, Doi & Sakai 2025).

This file is both the Blender extension's entry point and the top of the Python package
``urushi``. Blender-only modules are imported inside :func:`register`, so that
``import urushi.core`` works in any Python without bpy.
"""

from .core.version import __version__  # noqa: F401  (one place: core/version.py)


def register() -> None:
    """Register properties, operators, panels and the ``urushi`` CLI command with Blender."""
    from . import registration

    registration.register()


def unregister() -> None:
    """Undo :func:`register` in reverse order, leaving nothing behind."""
    from . import registration

    registration.unregister()
