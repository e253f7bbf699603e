"""Add-on preferences: defaults that belong to the user, not to a .blend file."""

from __future__ import annotations

import bpy

from .. import __package__ as base_package
from ..core.util import limits


def _set_limit(prefs: "UrushiPreferences", context: bpy.types.Context | None = None) -> None:
    """The preference is the process's memory limit (core.util.limits; the variable still wins)."""
    limits.set_session_limit(float(prefs.memory_limit_gib))


def apply_memory_limit() -> None:
    """Set the limit from the stored preference (at registration, when Blender starts)."""
    addon = bpy.context.preferences.addons.get(base_package)
    if addon is not None and addon.preferences is not None:
        _set_limit(addon.preferences)


class UrushiPreferences(bpy.types.AddonPreferences):
    """Preferences shown under Edit ▸ Preferences ▸ Add-ons ▸ Urushi."""

    bl_idname = base_package

    memory_limit_gib: bpy.props.FloatProperty(
        name="Memory limit", description="Refuse inputs that would need more memory than this",
        default=2.0, min=0.25, max=512.0, unit='NONE', subtype='NONE', update=_set_limit)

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
