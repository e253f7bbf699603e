"""Operator "Load Paper Presets": the paper's samples, merged into the scene's library."""

from __future__ import annotations

import bpy

from ._base import UrushiOperator


class URUSHI_OT_library_load_presets(UrushiOperator, bpy.types.Operator):
    """Add the samples published in the paper (lacquer C/D, acrylic, PVC, towel holder, sake cup), marked "from the paper\""""

    bl_idname = "urushi.library_load_presets"
    bl_label = "Load Paper Presets"

    def run(self, context: bpy.types.Context) -> None:
        from ..addon import library
        from ..core.calibration import library as core_library

        result = library.merge_into_scene(context.scene, core_library.presets())
        self.report({'INFO'}, f"Added {len(result.added)} paper samples ({len(result.identical)} already present"
                    + (f", {len(result.renamed)} renamed" if result.renamed else "") + ")")
