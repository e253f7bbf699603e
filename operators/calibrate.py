"""Operator "Calibrate R–m": fit eq. 13, store it and its plot on the scene."""

from __future__ import annotations

import bpy

from ..addon import images, jobs
from ..core.util.progress import ProgressCallback
from ._job import JobOperator

PLOT_IMAGE = "Urushi R–m calibration"


class URUSHI_OT_calibrate(JobOperator, bpy.types.Operator):
    """Fit m = c0 + c1·R (eq. 13) to the library's samples that have both R and m; store the result and the Fig. 14 plot in the .blend"""

    bl_idname = "urushi.calibrate"
    bl_label = "Calibrate R–m"

    def prepare(self, context: bpy.types.Context) -> jobs.Work:
        from ..addon import library
        from ..core.calibration import library as core_library
        from ..core.calibration.plots import plot_calibration

        lib, method = library.library_from_scene(context.scene), context.scene.urushi.calibration.method

        def work(progress: ProgressCallback, on_main: jobs.OnMain) -> tuple:
            cal = core_library.calibrate(lib, method=method)
            progress(0.5, "drawing the R–m plot")
            return cal, images.draw_plots(lambda folder: {"plot": plot_calibration(cal, folder / "calibration.png")})

        return work

    def apply(self, context: bpy.types.Context, result) -> None:
        from ..addon import library

        cal, drawn = result
        scene = context.scene
        plot_error = images.show_plots(scene.urushi.calibration, {"plot": PLOT_IMAGE}, drawn)
        if plot_error is not None:  # the fit is the result; the plot is optional (no matplotlib)
            self.report({'WARNING'}, f"calibration stored without its plot: {plot_error}")
        library.calibration_to_scene(scene, cal)
        self.report({'INFO'}, f"m = {cal.c0:.5g} + {cal.c1:.5g}·R, r = {cal.r:.4f}, n = {cal.n} ({cal.method})")
        if not cal.intervals_available:
            self.report({'WARNING'}, cal.note)
