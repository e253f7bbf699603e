"""Operator "Remove Sample": delete the active sample from the scene's library."""

from __future__ import annotations

import bpy

from ._base import UrushiOperator, no_active_sample


class URUSHI_OT_library_remove(UrushiOperator, bpy.types.Operator):
    """Remove the active sample from the scene's sample library"""

    bl_idname = "urushi.library_remove"
    bl_label = "Remove Sample"

    @classmethod
    def unavailable(cls, context: bpy.types.Context) -> str | None:
        return no_active_sample(context)

    def run(self, context: bpy.types.Context) -> None:
        props = context.scene.urushi
        index = props.library_index
        name = props.library[index].name
        props.library.remove(index)
        props.library_index = min(index, len(props.library) - 1)
        self.report({'INFO'}, f"Removed sample {name!r}")
