"""Operator "Preview measured material": a rendered swatch of the material on a sake cup (addon/swatch.py)."""

from __future__ import annotations

import bpy

from ._base import UrushiOperator


class URUSHI_OT_material_preview(UrushiOperator, bpy.types.Operator):
    """Render a small swatch of the active Urushi material on a sake cup, shown in the panel"""

    bl_idname = "urushi.material_preview"
    bl_label = "Preview Measured Material"

    @classmethod
    def unavailable(cls, context: bpy.types.Context) -> str | None:
        from ..addon import scenes

        obj = context.active_object
        if obj is None or obj.active_material is None:
            return "The active object has no material to preview"
        return scenes.preview_rendering()

    def run(self, context: bpy.types.Context) -> None:
        from ..addon.swatch import render_swatch
        from ..core.util.errors import UrushiInputError

        material = context.active_object.active_material
        try:
            image = render_swatch(material)
        except (RuntimeError, ValueError) as exc:  # Cycles refused the render
            raise UrushiInputError(f"preview of {material.name} failed: {exc}") from exc
        context.scene.urushi.material.preview_image = image
        self.report({'INFO'}, f"{image.name}: {image.size[0]} × {image.size[1]} px")
