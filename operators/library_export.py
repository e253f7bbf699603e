"""Operator "Export Samples": write the scene's library as JSON (or CSV, by extension)."""

from __future__ import annotations

import bpy
from bpy_extras.io_utils import ExportHelper

from ._base import UrushiOperator


class URUSHI_OT_library_export(UrushiOperator, bpy.types.Operator, ExportHelper):
    """Write the scene's sample library to a .json library file (or a .csv table)"""

    bl_idname = "urushi.library_export"
    bl_label = "Export Samples"
    bl_options = {'REGISTER'}  # writes a file, changes no Blender data

    filename_ext = ".json"
    filter_glob: bpy.props.StringProperty(default="*.json;*.csv", options={'HIDDEN'})

    def check(self, context: bpy.types.Context) -> bool:
        # ExportHelper would force ".json"; keep a ".csv" the user typed.
        if self.filepath.lower().endswith(".csv"):
            return False
        return super().check(context)

    def run(self, context: bpy.types.Context) -> None:
        from ..addon import library
        from ..core.calibration import library as core_library

        from ..core.calibration.library_file import add_to_file

        lib = library.library_from_scene(context.scene)
        if self.filepath.lower().endswith(".csv"):
            path = core_library.to_csv(lib, self.filepath)
        else:  # merged under the file's lock: samples another process added are kept
            add_to_file(self.filepath, lib)
            path = self.filepath
        self.report({'INFO'}, f"Wrote {len(lib.samples)} samples to {path}")
