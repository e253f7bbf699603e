"""Operator "Apply Sample to Selected": a measured material from the active sample, on the selected objects."""

from __future__ import annotations

import bpy


class URUSHI_OT_library_apply(bpy.types.Operator):
    """Build a material from the active sample (its m, or its R through the scene's calibration) and assign it to the selected objects"""

    bl_idname = "urushi.library_apply"
    bl_label = "Apply Sample to Selected"
    bl_options = {'REGISTER', 'UNDO'}

    builder: bpy.props.EnumProperty(name="Builder", default="cook-torrance", items=[
        ("cook-torrance", "Cook–Torrance (Beckmann)", "Cycles: eq. 14 with the Beckmann m as measured"),
        ("principled", "Principled (GGX-matched)", "Cycles and EEVEE: Principled BSDF, GGX matched to m"),
    ])

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        from ..addon import library

        return library.active_sample(context.scene) is not None and bool(context.selected_objects)

    def execute(self, context: bpy.types.Context) -> set[str]:
        from ..addon import library, materials
        from ..core.util.errors import UrushiInputError

        scene = context.scene
        item = library.active_sample(scene)
        if item is None:
            self.report({'ERROR'}, "No active sample; select one in the library list")
            return {'CANCELLED'}
        try:
            R = item.R if item.has_R else None
            warnings: tuple[str, ...] = ()
            if item.has_m:
                m, calibration = item.m, ""
            elif R is not None:
                cal = library.calibration_from_scene(scene)
                pred = cal.predict_m(R)
                warnings = pred.warnings
                m, calibration = pred.m, f"{cal.source}: m = {cal.c0:.6g} + {cal.c1:.6g}·R"
            else:
                raise UrushiInputError(f"sample {item.name!r} has neither m nor R; measure one of them first")
            kwargs = {"builder": self.builder,
                      "provenance": {"R": R, "calibration": calibration, "sample": item.name,
                                     "warnings": list(warnings)}}
            if item.has_ior:
                kwargs["ior"] = item.ior
            if item.has_color:
                kwargs["base_color"] = tuple(item.color)
            material = materials.build_material(f"Urushi {item.name}", m, **kwargs)
        except UrushiInputError as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        for line in materials.material_provenance(material)["warnings"]:
            self.report({'WARNING'}, line)
        names = materials.assign(material, context.selected_objects)
        if not names:
            self.report({'WARNING'}, f"Material {material.name!r} built, but no selected object can hold a material")
        else:
            self.report({'INFO'}, f"{material.name} (m = {m:.5g}) on {', '.join(names)}")
        return {'FINISHED'}
