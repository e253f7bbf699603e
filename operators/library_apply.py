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
        from ..core.util.errors import UrushiInputError

        scene = context.scene
        item = library.active_sample(scene)
        R = item.R if item.has_R else None
        if item.has_m:
            m, calibration = item.m, ""
        elif R is not None:
            cal = library.calibration_from_scene(scene)
            pred = cal.predict_m(R)
            self.warn(pred.warnings)
            m, calibration = pred.m, f"{cal.source}: m = {cal.c0:.6g} + {cal.c1:.6g}·R"
        else:
            raise UrushiInputError(f"sample {item.name!r} has neither m nor R; measure one of them first")
        kwargs = {"builder": self.builder,
                  "provenance": {"R": R, "calibration": calibration, "sample": item.name}}
        if item.has_ior:
            kwargs["ior"] = item.ior
        if item.has_color:
            kwargs["base_color"] = tuple(item.color)
        material = materials.build_material(f"Urushi {item.name}", m, **kwargs)
        names = materials.assign(material, context.selected_objects)
        if not names:
            self.report({'WARNING'}, f"Material {material.name!r} built, but no selected object can hold a material")
        else:
            self.report({'INFO'}, f"{material.name} (m = {m:.5g}) on {', '.join(names)}")
