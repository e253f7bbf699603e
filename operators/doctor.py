"""Operator "Check Urushi's dependencies": the CLI's ``doctor`` from inside Blender."""

from __future__ import annotations

import bpy

from ._base import UrushiOperator


class URUSHI_OT_doctor(UrushiOperator, bpy.types.Operator):
    """Check that numpy, scipy, OpenImageIO, rawpy and colour-science can be imported"""

    bl_idname = "urushi.doctor"
    bl_label = "Check Dependencies"
    bl_options = {'REGISTER'}

    def run(self, context: bpy.types.Context) -> set[str] | None:
        from ..core.util import environment

        report = environment.dependency_report()
        missing = [name for name, entry in report.items() if not entry["importable"]]
        for name, entry in report.items():
            self.report({'INFO'}, f"{name} {entry['version'] or 'missing'}")
        if missing:
            self.report({'ERROR'}, "Missing: " + ", ".join(missing) +
                        " (reinstall the Urushi extension for this platform)")
            return {'CANCELLED'}
        self.report({'INFO'}, "All dependencies importable")
