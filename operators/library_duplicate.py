"""Operator "Duplicate Sample": copy the active sample under a new name."""

from __future__ import annotations

import bpy


class URUSHI_OT_library_duplicate(bpy.types.Operator):
    """Copy the active sample under a new name (e.g. to record a re-measurement)"""

    bl_idname = "urushi.library_duplicate"
    bl_label = "Duplicate Sample"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        from ..addon import library

        return library.active_sample(context.scene) is not None

    def execute(self, context: bpy.types.Context) -> set[str]:
        from ..addon import library
        from ..core.util.errors import UrushiInputError

        scene = context.scene
        props = scene.urushi
        item = library.active_sample(scene)
        if item is None:
            self.report({'ERROR'}, "No active sample to duplicate; select one in the list")
            return {'CANCELLED'}
        record = library.sample_to_record(item)
        record["name"] = library.unique_name(scene, f"{record['name']} copy")
        record["created"] = record["modified"] = ""
        try:
            library.record_to_sample(scene, record)
        except UrushiInputError as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        props.library_index = len(props.library) - 1
        return {'FINISHED'}
