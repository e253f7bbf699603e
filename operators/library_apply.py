"""Operator "Apply Sample to Selected": a measured material from the active sample, on the selected objects."""

from __future__ import annotations

import bpy

from ..addon.material_props import BUILDER_ITEMS
from ._base import UrushiOperator, no_active_sample


class URUSHI_OT_library_apply(UrushiOperator, bpy.types.Operator):
    """Build a material from the active sample (its m, or its R through the scene's calibration) and assign it to the selected objects"""

    bl_idname = "urushi.library_apply"
    bl_label = "Apply Sample to Selected"

    builder: bpy.props.EnumProperty(name="Builder", default="cook-torrance", items=BUILDER_ITEMS)

    @classmethod
    def unavailable(cls, context: bpy.types.Context) -> str | None:
        if not context.selected_objects:
            return "Select the objects that get the material"
        return no_active_sample(context)

    def run(self, context: bpy.types.Context) -> None:
        from ..addon import library, materials

        item = library.active_sample(context.scene)
        # The scene's library and calibration: the same path as the sidebar's Measured Material.
        inputs = materials.resolve_inputs(sample=item.name, scene=context.scene)
        material = materials.build_material(inputs.name, inputs.m, builder=self.builder, ior=inputs.ior,
                                            base_color=inputs.base_color, provenance=inputs.provenance())
        self.warn(materials.material_provenance(material)["warnings"])   # the input warnings included
        names = materials.assign(material, context.selected_objects)
        if not names:
            self.report({'WARNING'}, f"Material {material.name!r} built, but no selected object can hold a material")
        else:
            self.report({'INFO'}, f"{material.name} (m = {inputs.m:.5g}) on {', '.join(names)}")
