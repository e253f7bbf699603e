"""Operator "Import Samples": merge a library JSON or a CSV table into the scene's library."""

from __future__ import annotations

import bpy
from bpy_extras.io_utils import ImportHelper

from ._base import UrushiOperator


class URUSHI_OT_library_import(UrushiOperator, bpy.types.Operator, ImportHelper):
    """Merge samples from an Urushi library (.json) or a table (.csv) into the scene's library; name conflicts are renamed, nothing is lost"""

    bl_idname = "urushi.library_import"
    bl_label = "Import Samples"

    filename_ext = ".json"
    filter_glob: bpy.props.StringProperty(default="*.json;*.csv", options={'HIDDEN'})

    def run(self, context: bpy.types.Context) -> None:
        from ..addon import library
        from ..core.calibration import library as core_library

        result = library.merge_into_scene(context.scene, core_library.read_any(self.filepath))
        msg = f"Imported {len(result.added)} new, {len(result.identical)} already present"
        if result.renamed:
            msg += ", renamed " + ", ".join(f"{a!r} → {b!r}" for a, b in result.renamed)
        self.report({'INFO'}, msg)
