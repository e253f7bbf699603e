"""Operators "Create measured material" and "Rebuild measured material" (paper §6.1)."""

from __future__ import annotations

import bpy

from ..addon.material_props import BUILDERS


def _report_all(op: bpy.types.Operator, lines) -> None:
    for line in lines:
        op.report({'WARNING'}, line)


class URUSHI_OT_create_material(bpy.types.Operator):
    """Create a measured material from m, R or a library sample and assign it to the selected objects"""

    bl_idname = "urushi.create_material"
    bl_label = "Create Measured Material"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context: bpy.types.Context) -> set[str]:
        from ..addon import material_inputs, materials
        from ..core.util.errors import UrushiError

        props = context.scene.urushi.material
        try:
            inputs = material_inputs.resolve_inputs(
                m=props.m if props.source == 'M' else None,
                R=props.R if props.source == 'R' else None,
                sample=props.sample if props.source == 'SAMPLE' else None,
                library_path=bpy.path.abspath(props.library_path) or None,
                calibration_path=bpy.path.abspath(props.calibration_path) or None,
                ior=props.ior if props.source != 'SAMPLE' else None,
                spectrum_path=bpy.path.abspath(props.spectrum_path) or None,
                illuminant=props.illuminant or "D65", base_color=tuple(props.base_color))
            mat = materials.build_material(inputs.name, inputs.m, builder=props.builder, ior=inputs.ior,
                                           base_color=inputs.base_color, provenance=inputs.provenance())
        except (UrushiError, ValueError, OSError) as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        assigned = materials.assign(mat, context.selected_objects)
        _report_all(self, materials.material_provenance(mat)["warnings"])  # input warnings included
        where = f" on {', '.join(assigned)}" if assigned else " (no mesh selected: kept with a fake user)"
        if not assigned:
            mat.use_fake_user = True
        self.report({'INFO'}, f"{mat.name}: m = {inputs.m:.5g}, {props.builder}{where}")
        return {'FINISHED'}


class URUSHI_OT_rebuild_material(bpy.types.Operator):
    """Rebuild the active Urushi material from its provenance, optionally with the other builder"""

    bl_idname = "urushi.rebuild_material"
    bl_label = "Rebuild Measured Material"
    bl_options = {'REGISTER', 'UNDO'}

    builder: bpy.props.EnumProperty(name="Builder", items=[('KEEP', "Same builder", "Keep its builder")] + BUILDERS,
                                    default='KEEP')

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        from ..addon.materials import is_urushi_material

        return is_urushi_material(getattr(context, "material", None))

    def execute(self, context: bpy.types.Context) -> set[str]:
        from ..addon import materials
        from ..core.util.errors import UrushiError

        mat = context.material
        try:
            materials.rebuild(mat, builder=None if self.builder == 'KEEP' else self.builder)
        except (UrushiError, ValueError) as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        _report_all(self, materials.material_provenance(mat)["warnings"])
        self.report({'INFO'}, f"{mat.name} rebuilt ({materials.material_provenance(mat)['builder']})")
        return {'FINISHED'}
