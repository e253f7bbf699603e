"""Operators "Create measured material" and "Rebuild measured material" (paper §6.1)."""

from __future__ import annotations

import math

import bpy

from ..addon.material_props import BUILDER_ITEMS
from ._base import UrushiOperator


class URUSHI_OT_create_material(UrushiOperator, bpy.types.Operator):
    """Create a measured material from m, R or a library sample and assign it to the selected objects"""

    bl_idname = "urushi.create_material"
    bl_label = "Create Measured Material"
    handled = UrushiOperator.handled + (ValueError,)

    # Anisotropic (docs/materials.md): m (from m, R or the sample) is then the rougher axis m_u.
    # SKIP_SAVE: each call starts isotropic; a remembered m_v would make the next material anisotropic unasked.
    m_v: bpy.props.FloatProperty(name="m_v", default=0.0, min=0.0, max=1.0, precision=5, step=0.01,
                                 options={'SKIP_SAVE'},
                                 description="Beckmann m along v, the smoother axis (≤ m; fit-flat --anisotropic's "
                                             "m_v): 0 makes an isotropic material")
    anisotropy_angle: bpy.props.FloatProperty(name="Anisotropy Angle", default=0.0, subtype='ANGLE',
                                              options={'SKIP_SAVE'},
                                              description="Angle of the rougher axis u from the scan's +x, along the "
                                                          "UV map's u on the object (fit-flat --anisotropic's angle)")
    tangent_uv_map: bpy.props.StringProperty(name="Tangent UV Map", default="", options={'SKIP_SAVE'},
                                             description="UV map whose u is the scan's +x on the object (empty: the "
                                                         "active UV map)")

    def run(self, context: bpy.types.Context) -> None:
        from ..addon import materials

        props = context.scene.urushi.material
        inputs = materials.resolve_inputs(
            m=props.m if props.source == 'M' else None,
            R=props.R if props.source == 'R' else None,
            sample=props.sample if props.source == 'SAMPLE' else None,
            library_path=bpy.path.abspath(props.library_path) or None,
            calibration_path=bpy.path.abspath(props.calibration_path) or None,
            ior=props.ior if props.source != 'SAMPLE' else None,
            spectrum_path=bpy.path.abspath(props.spectrum_path) or None,
            illuminant=props.illuminant or "D65", base_color=tuple(props.base_color), scene=context.scene)
        mat = materials.build_material(inputs.name, inputs.m, builder=props.builder, ior=inputs.ior,
                                       base_color=inputs.base_color, provenance=inputs.provenance(),
                                       m_v=self.m_v or None, anisotropy_angle_deg=math.degrees(self.anisotropy_angle),
                                       tangent_uv_map=self.tangent_uv_map)
        assigned = materials.assign(mat, context.selected_objects)
        self.warn(materials.material_provenance(mat)["warnings"])   # the input warnings included
        where = f" on {', '.join(assigned)}" if assigned else " (no mesh selected: kept with a fake user)"
        if not assigned:
            mat.use_fake_user = True
        self.report({'INFO'}, f"{mat.name}: m = {inputs.m:.5g}, {props.builder}{where}")


class URUSHI_OT_rebuild_material(UrushiOperator, bpy.types.Operator):
    """Rebuild the active Urushi material from its provenance, optionally with the other builder"""

    bl_idname = "urushi.rebuild_material"
    bl_label = "Rebuild Measured Material"
    handled = UrushiOperator.handled + (ValueError,)

    builder: bpy.props.EnumProperty(name="Builder", items=[('KEEP', "Same Builder", "Keep its builder")] + BUILDER_ITEMS,
                                    default='KEEP')

    @classmethod
    def unavailable(cls, context: bpy.types.Context) -> str | None:
        from ..addon.materials import is_urushi_material

        if not is_urushi_material(getattr(context, "material", None)):
            return "The active material was not made by Urushi (Create Measured Material makes one)"
        return None

    def run(self, context: bpy.types.Context) -> None:
        from ..addon import materials

        mat = context.material
        materials.rebuild(mat, builder=None if self.builder == 'KEEP' else self.builder)
        self.warn(materials.material_provenance(mat)["warnings"])
        self.report({'INFO'}, f"{mat.name} rebuilt ({materials.material_provenance(mat)['builder']})")
