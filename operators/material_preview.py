"""Operator "Preview measured material": a rendered swatch of the material on a sake cup (addon/swatch.py)."""

from __future__ import annotations

import bpy


class URUSHI_OT_material_preview(bpy.types.Operator):
    """Render a small swatch of the active Urushi material on a sake cup, shown in the panel"""

    bl_idname = "urushi.material_preview"
    bl_label = "Preview Measured Material"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        obj = context.active_object
        return obj is not None and obj.active_material is not None

    def execute(self, context: bpy.types.Context) -> set[str]:
        material = context.active_object.active_material
        from ..addon.swatch import render_swatch

        try:
            image = render_swatch(material)
        except (RuntimeError, ValueError) as exc:
            self.report({'ERROR'}, f"preview of {material.name} failed: {exc}")
            return {'CANCELLED'}
        context.scene.urushi.material.preview_image = image
        self.report({'INFO'}, f"{image.name}: {image.size[0]} × {image.size[1]} px")
        return {'FINISHED'}
