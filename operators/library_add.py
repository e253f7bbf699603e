"""Operator "Add Sample": a new, empty sample in the scene's library."""

from __future__ import annotations

import bpy


class URUSHI_OT_library_add(bpy.types.Operator):
    """Add an empty sample to the scene's sample library"""

    bl_idname = "urushi.library_add"
    bl_label = "Add Sample"
    bl_options = {'REGISTER', 'UNDO'}

    name: bpy.props.StringProperty(name="Name", default="Sample")

    def execute(self, context: bpy.types.Context) -> set[str]:
        from ..addon import library
        from ..core.util.errors import UrushiInputError

        scene = context.scene
        try:
            library.add_or_update_sample(scene, library.unique_name(scene, self.name.strip() or "Sample"))
        except UrushiInputError as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        scene.urushi.library_index = len(scene.urushi.library) - 1
        return {'FINISHED'}
