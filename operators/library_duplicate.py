"""Operator "Duplicate Sample": copy the active sample under a new name."""

from __future__ import annotations

import bpy

from ._base import UrushiOperator, no_active_sample


class URUSHI_OT_library_duplicate(UrushiOperator, bpy.types.Operator):
    """Copy the active sample under a new name (e.g. to record a re-measurement)"""

    bl_idname = "urushi.library_duplicate"
    bl_label = "Duplicate Sample"

    @classmethod
    def unavailable(cls, context: bpy.types.Context) -> str | None:
        return no_active_sample(context)

    def run(self, context: bpy.types.Context) -> None:
        from ..addon import library

        scene = context.scene
        record = library.sample_to_record(library.active_sample(scene))
        record["name"] = library.unique_name(scene, f"{record['name']} copy")
        record["created"] = record["modified"] = ""
        library.record_to_sample(scene, record)
        scene.urushi.library_index = len(scene.urushi.library) - 1
