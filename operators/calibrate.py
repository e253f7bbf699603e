"""Operator "Calibrate R–m": fit eq. 13, store it and its plot on the scene."""

from __future__ import annotations

import os
import tempfile

import bpy

PLOT_IMAGE = "Urushi R–m calibration"


class URUSHI_OT_calibrate(bpy.types.Operator):
    """Fit m = c0 + c1·R (eq. 13) to the library's samples that have both R and m; store the result and the Fig. 14 plot in the .blend"""

    bl_idname = "urushi.calibrate"
    bl_label = "Calibrate R–m"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context: bpy.types.Context) -> set[str]:
        from ..addon import library
        from ..core.calibration import library as core_library
        from ..core.util.errors import UrushiInputError
        from ..core.calibration.plots import plot_calibration

        scene = context.scene
        props = scene.urushi.calibration
        try:
            cal = core_library.calibrate(library.library_from_scene(scene), method=props.method)
        except UrushiInputError as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        image = None
        with tempfile.TemporaryDirectory() as tmp:
            png = os.path.join(tmp, "calibration.png")
            old = bpy.data.images.get(PLOT_IMAGE)
            if old is not None:  # removed even when no new plot comes: it shows an older calibration
                bpy.data.images.remove(old)
            try:
                plot_calibration(cal, png)
            except ImportError as exc:  # the fit is the result; the plot is optional (no matplotlib)
                self.report({'WARNING'}, f"calibration stored without its plot: {exc}")
            else:
                image = bpy.data.images.load(png)
                image.name = PLOT_IMAGE
                image.pack()  # the plot travels with the .blend; the temporary file goes away
        if image is not None:
            image.preview_ensure()  # draw() may only read, so the panel's preview is made here
        library.calibration_to_scene(scene, cal, image)
        self.report({'INFO'}, f"m = {cal.c0:.5g} + {cal.c1:.5g}·R, r = {cal.r:.4f}, n = {cal.n} ({cal.method})")
        if not cal.intervals_available:
            self.report({'WARNING'}, cal.note)
        return {'FINISHED'}
