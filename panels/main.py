"""The parent panel of the Urushi sidebar tab: version, the workflow in one line, the dependency check."""

from __future__ import annotations

import bpy

from ..core.version import __version__


class URUSHI_PT_main(bpy.types.Panel):
    """Urushi: measured gloss workflow"""

    bl_idname = "URUSHI_PT_main"
    bl_label = "Urushi"
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Urushi"

    def draw(self, context: bpy.types.Context) -> None:
        layout = self.layout
        row = layout.split(factor=0.36, align=True)
        row.label(text=f"Urushi {__version__}")
        row.operator("urushi.doctor", text="Check Dependencies", icon='CHECKMARK')
        layout.label(text="Scan → R · Photo → m · Material")
