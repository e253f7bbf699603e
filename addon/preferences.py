"""Add-on preferences: defaults that belong to the user, not to a .blend file."""

from __future__ import annotations

import threading

import bpy

from .. import __package__ as base_package
from ..core.util import limits


_last_read_gib: list[float | None] = [None]


def preference_limit_gib() -> float | None:
    """The "Memory limit" preference (GiB), read on the main thread; worker threads (jobs) get
    the value last read there, since bpy data is not for other threads."""
    if threading.current_thread() is threading.main_thread():
        addon = bpy.context.preferences.addons.get(base_package)
        prefs = addon.preferences if addon is not None else None
        _last_read_gib[0] = float(prefs.memory_limit_gib) if prefs is not None else None
    return _last_read_gib[0]


def apply_memory_limit() -> None:
    """Make the preference the process's memory limit (core.util.limits; the variable still wins)."""
    limits.set_session_source(preference_limit_gib)
    preference_limit_gib()  # read once here, on the main thread, for jobs started before any check


class UrushiPreferences(bpy.types.AddonPreferences):
    """Preferences shown under Edit ▸ Preferences ▸ Add-ons ▸ Urushi."""

    bl_idname = base_package

    memory_limit_gib: bpy.props.FloatProperty(
        name="Memory limit", description="Refuse inputs that would need more memory than this",
        default=2.0, min=0.25, max=512.0, unit='NONE', subtype='NONE')

    asset_folder: bpy.props.StringProperty(
        name="Asset Library Folder", subtype='DIR_PATH',
        description="Folder of the published 'Urushi Measured' .blend (Publish as Assets writes there)")

    def draw(self, context: bpy.types.Context) -> None:
        layout = self.layout
        layout.prop(self, "memory_limit_gib", text="Memory limit (GiB)")
        row = layout.row(align=True)
        row.prop(self, "asset_folder")
        sub = row.row(align=True)
        sub.enabled = bool(self.asset_folder)
        sub.operator("urushi.register_asset_library", icon='ASSET_MANAGER').directory = self.asset_folder


classes = (UrushiPreferences,)
