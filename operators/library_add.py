"""Operator "Add Sample": a new, empty sample in the scene's library."""

from __future__ import annotations

import bpy

from ._base import UrushiOperator


class URUSHI_OT_library_add(UrushiOperator, bpy.types.Operator):
    """Add an empty sample to the scene's sample library"""

    bl_idname = "urushi.library_add"
    bl_label = "Add Sample"

    name: bpy.props.StringProperty(name="Name", default="Sample")

    def run(self, context: bpy.types.Context) -> None:
        from ..addon import library

        scene = context.scene
        library.add_or_update_sample(scene, library.unique_name(scene, self.name.strip() or "Sample"))
        scene.urushi.library_index = len(scene.urushi.library) - 1
