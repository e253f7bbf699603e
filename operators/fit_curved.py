"""Operator "Fit Roughness to Photo": Beckmann m of a curved object from an HDR photo (paper §6.2).

In the UI it is modal: the fit's numpy work runs in a worker thread, every Blender call
(renders, materials) is handed to the main thread and served by the modal timer, the
progress shows in the panel and the status bar, and Esc cancels. In background mode
(``blender -b``) it runs synchronously.
"""

from __future__ import annotations

import queue
import threading

import bpy


class URUSHI_OT_fit_curved(bpy.types.Operator):
    """Fit Beckmann roughness m to an HDR photo of the capture scene's object (Esc cancels)"""

    bl_idname = "urushi.fit_curved"
    bl_label = "Fit Roughness to Photo"
    bl_options = {'REGISTER', 'UNDO'}

    def _prepare(self, context):
        """Settings, capture, the capture scene and its recorded object, the photo and the fit options.

        The fit renders Urushi's capture scene (never the user's, whose other objects would be
        in the renders) and the object recorded there when it was built.
        """
        from ..addon import scenes
        from ..addon.capture_props import capture_of
        from ..core import hdr
        from ..core.capture import mesh_io
        from ..core.util.errors import UrushiInputError

        props = context.scene.urushi.capture
        image = hdr.read(bpy.path.abspath(props.hdr_path))
        h, w = image.rgb.shape[:2]
        cap = capture_of(props).replace(width=w, height=h)
        mesh = mesh_io.read_mesh(bpy.path.abspath(props.mesh_path), props.mesh_units) if props.mesh_path else None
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
        return props, cap, target, obj, image, kwargs

    def _store(self, context, props, res) -> None:
        import json
        import tempfile
        from pathlib import Path

        from ..core.fit import curved

        props.has_result = True
        props.m, props.m_stderr = res.m, res.m_stderr if res.m_stderr == res.m_stderr else 0.0
        props.R = res.R if res.R is not None else 0.0
        props.renders, props.seconds = res.renders, res.seconds
        props.plan_json = json.dumps(res.plan)
        path = Path(tempfile.gettempdir()) / "urushi_fit_curved_profile.png"
        curved.plot_profiles(res, path)
        img = bpy.data.images.load(str(path), check_existing=False)
        img.pack()
        if props.plot_image is not None:
            bpy.data.images.remove(props.plot_image)
        props.plot_image = img
        props.status = f"m = {res.m:.5g} ± {props.m_stderr:.2g}, {res.renders} renders, {res.seconds:.1f} s"
        for w in res.warnings:
            self.report({'WARNING'}, w)

    def execute(self, context):
        from ..addon import curved as fit
        from ..core.util.errors import UrushiError

        try:
            props, cap, target, obj, image, kwargs = self._prepare(context)
            res = fit.fit_curved(target, cap, obj, image.rgb, image.valid, **kwargs)
        except (UrushiError, OSError, ValueError) as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        self._store(context, props, res)
        self.report({'INFO'}, props.status)
        return {'FINISHED'}

    def invoke(self, context, event):
        if bpy.app.background:
            return self.execute(context)
        from ..addon import curved as fit
        from ..core.util.errors import UrushiError
        from ..core.util.progress import Cancelled

        try:
            props, cap, target, obj, image, kwargs = self._prepare(context)
        except (UrushiError, OSError, ValueError) as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        self._props = props
        self._requests: queue.Queue = queue.Queue()
        self._cancel = threading.Event()
        self._outcome: dict = {}
        self._fraction, self._message = 0.0, "starting"

        def on_main(fn):
            reply: queue.Queue = queue.Queue(maxsize=1)
            self._requests.put((fn, reply))
            ok, value = reply.get()
            if not ok:
                raise value
            return value

        def progress(fraction, message):
            if self._cancel.is_set():
                raise Cancelled()
            self._fraction, self._message = fraction, message

        def work():
            try:
                self._outcome["result"] = fit.fit_curved(target, cap, obj, image.rgb, image.valid,
                                                         progress=progress, on_main=on_main, **kwargs)
            except BaseException as exc:  # handed to the main thread, reported there
                self._outcome["error"] = exc

        props.running, props.progress, props.status = True, 0.0, "fitting…"
        self._thread = threading.Thread(target=work, daemon=True)
        self._thread.start()
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.05, window=context.window)
        wm.modal_handler_add(self)
        wm.progress_begin(0, 100)
        return {'RUNNING_MODAL'}

    def modal(self, context, event):
        if event.type == 'ESC':
            self._cancel.set()
        if event.type != 'TIMER':
            return {'PASS_THROUGH'}
        while True:  # serve the worker's Blender calls on the main thread
            try:
                fn, reply = self._requests.get_nowait()
            except queue.Empty:
                break
            if self._cancel.is_set():
                from ..core.util.progress import Cancelled
                reply.put((False, Cancelled()))
                continue
            try:
                reply.put((True, fn()))
            except BaseException as exc:
                reply.put((False, exc))
        self._props.progress = self._fraction
        self._props.status = self._message
        context.window_manager.progress_update(int(100 * self._fraction))
        if context.area:
            context.area.tag_redraw()
        if self._thread.is_alive():
            return {'RUNNING_MODAL'}
        return self._finish(context)

    def _finish(self, context):
        from ..core.util.errors import UrushiError
        from ..core.util.progress import Cancelled

        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        self._props.running = False
        error = self._outcome.get("error")
        if isinstance(error, Cancelled):
            self._props.status = "cancelled"
            self.report({'WARNING'}, "Fit cancelled")
            return {'CANCELLED'}
        if error is not None:
            self._props.status = f"error: {error}"
            if not isinstance(error, (UrushiError, OSError, ValueError)):
                raise error
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        self._store(context, self._props, self._outcome["result"])
        self.report({'INFO'}, self._props.status)
        return {'FINISHED'}

    def cancel(self, context):
        self._cancel.set()
        self._thread.join(timeout=5.0)
        context.window_manager.event_timer_remove(self._timer)
        context.window_manager.progress_end()
        self._props.running = False
