"""Registers everything with Blender, in order, and unregisters it in reverse.

Order matters: property groups before the properties that point to them, operators before
the panels that draw their buttons. The ``urushi`` command for ``blender -c urushi`` is
registered last and removed first.
"""

from __future__ import annotations

import bpy

from . import operators, panels
from .panels import menus
from .addon import preferences, properties
from .core.util import limits

_cli_handle = None


def _classes() -> tuple[type, ...]:
    return preferences.classes + properties.classes + operators.classes + panels.classes + menus.classes


def _cli_command(argv: list[str]) -> int:
    from .cli import main

    return main(argv)


def register() -> None:
    """Register every class, the scene properties, menu entries and the CLI command."""
    global _cli_handle
    for cls in _classes():
        bpy.utils.register_class(cls)
    properties.register_pointers()
    preferences.apply_memory_limit()
    menus.register_menus()
    if hasattr(bpy.utils, "register_cli_command"):  # Blender 4.2+
        _cli_handle = bpy.utils.register_cli_command("urushi", _cli_command)


def unregister() -> None:
    """Reverse of :func:`register`."""
    global _cli_handle
    if _cli_handle is not None:
        bpy.utils.unregister_cli_command(_cli_handle)
        _cli_handle = None
    menus.unregister_menus()
    limits.set_session_source(None)
    limits.set_session_limit(None)
    properties.unregister_pointers()
    for cls in reversed(_classes()):
        bpy.utils.unregister_class(cls)
