"""Operator "Fit Roughness to Photo": Beckmann m of a curved object from an HDR photo (paper §6.2).

It runs through the job runner (operators/_job.py): started from the UI the fit's numpy work runs
in a worker thread, every Blender call (renders, materials) is handed to the main thread, the
progress shows in the panel and the status bar, and Esc cancels; from a script or in background
mode (``blender -b``) it runs inline.
"""

from __future__ import annotations

from pathlib import Path

import bpy

from ..addon import images, jobs
from ..core.util.progress import ProgressCallback
from ._job import JobOperator


def _draw_profiles(curved, res, folder: Path) -> dict[str, Path]:
    path = folder / "fit_curved_profile.png"
    curved.plot_profiles(res, path)
    return {"plot_image": path}


class URUSHI_OT_fit_curved(JobOperator, bpy.types.Operator):
    """Fit Beckmann roughness m to an HDR photo of the capture scene's object (Esc cancels)"""

    bl_idname = "urushi.fit_curved"
    bl_label = "Fit Roughness to Photo"
    handled = JobOperator.handled + (ValueError,)

    def prepare(self, context: bpy.types.Context) -> jobs.Work:
        """Settings, capture, the capture scene and its recorded object, the photo and the fit options.

        The fit renders Urushi's capture scene (never the user's, whose other objects would be
        in the renders) and the object recorded there when it was built.
        """
        from ..addon import curved as fit
        from ..addon import scenes
        from ..addon.capture_props import capture_of
        from ..core.capture.photo import read_photo_inputs
        from ..core.fit import curved
        from ..core.util.errors import UrushiInputError

        props = context.scene.urushi.capture
        inputs = read_photo_inputs(bpy.path.abspath(props.hdr_path),
                                   lambda size: capture_of(props).replace(width=size[0], height=size[1]),
                                   bpy.path.abspath(props.mesh_path) if props.mesh_path else None, props.mesh_units)
        image, cap, mesh = inputs.photo, inputs.capture, inputs.mesh
        target = scenes.find_capture_scene(context.scene)
        obj = scenes.capture_object(target) if target is not None else None
        if obj is None or target.camera is None:
            raise UrushiInputError("no capture scene to render: press Build Capture Scene first")
        if props.object is not None and not props.mesh_path and props.object != obj:
            raise UrushiInputError(f"the capture scene was built with '{obj.name}', not '{props.object.name}': "
                                   "press Build Capture Scene again")
        # The photo's size sets the camera's resolution and focal length in pixels.
        scenes.configure_camera(target, target.camera, cap)
        kwargs = dict(method=props.method, amplitude=props.amplitude, profile=props.profile, ior=props.ior,
                      mesh=mesh, concave=None if mesh is not None else False, noise_target=props.noise_target)
        props.running, props.progress, props.status = True, 0.0, "fitting…"

        def work(progress: ProgressCallback, on_main: jobs.OnMain) -> tuple:
            # Blender is reached only through on_main: fit_curved hands its renders to the main thread.
            res = fit.fit_curved(target, cap, obj, image.rgb, image.valid, progress=progress, on_main=on_main,
                                 **kwargs)
            return res, images.draw_plots(lambda folder: _draw_profiles(curved, res, folder))

        return work

    def on_progress(self, context: bpy.types.Context, fraction: float, message: str) -> None:
        props = context.scene.urushi.capture
        props.progress, props.status = fraction, message

    def on_end(self, context: bpy.types.Context, error: str | None) -> None:
        props = context.scene.urushi.capture
        props.running = False
        if error is not None:
            props.status = error

    def apply(self, context: bpy.types.Context, result) -> None:
        import json

        res, drawn = result
        props = context.scene.urushi.capture
        props.has_result = True
        props.m, props.m_stderr = res.m, res.m_stderr if res.m_stderr == res.m_stderr else 0.0
        props.R = res.R if res.R is not None else 0.0
        props.renders, props.seconds = res.renders, res.seconds
        props.plan_json = json.dumps(res.plan)
        plot_error = images.show_plots(props, {"plot_image": "Urushi curved fit"}, drawn)
        props.status = f"m = {res.m:.5g} ± {props.m_stderr:.2g}, {res.renders} renders, {res.seconds:.1f} s"
        self.warn(res.warnings)
        if plot_error is not None:
            self.report({'WARNING'}, f"no plot: {plot_error}")
        self.report({'INFO'}, props.status)
