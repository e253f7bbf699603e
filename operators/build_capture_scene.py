"""Operator "Build Capture Scene": camera, light and object of the capture description (paper §6).

The capture is built in its own scene (:func:`urushi.addon.scenes.capture_scene`), so the
user's scene, its render settings and its other objects are never touched; the chosen
existing object is linked into it (shared, not copied or moved).
"""

from __future__ import annotations

import json

import bpy

from ._base import UrushiOperator


class URUSHI_OT_build_capture_scene(UrushiOperator, bpy.types.Operator):
    """Build the Cycles capture scene (camera, light, object, black world) in a scene of its own and apply its simulation plan"""

    bl_idname = "urushi.build_capture_scene"
    bl_label = "Build Capture Scene"

    @classmethod
    def unavailable(cls, context: bpy.types.Context) -> str | None:
        from ..addon import scenes

        return scenes.preview_rendering()

    def run(self, context: bpy.types.Context) -> None:
        from ..addon import render, scenes
        from ..addon.capture_props import capture_of, copy_settings
        from ..core.capture import mesh_io, simulation_plan

        props = context.scene.urushi.capture
        cap = capture_of(props)
        mesh = mesh_io.read_mesh(bpy.path.abspath(props.mesh_path), props.mesh_units) if props.mesh_path else None
        plan = simulation_plan.make_plan(cap, mesh, concave=None if mesh is not None else False,
                                         noise_target=props.noise_target)
        obj = props.object if mesh is None else None
        # Built from the capture scene itself, the user's scene is the one it was built from.
        source = scenes.source_scene(context.scene) if scenes.is_capture_scene(context.scene) else context.scene
        target = scenes.capture_scene(source=source, keep=(obj,) if obj is not None else ())
        built = scenes.build_capture_scene(target, cap, mesh=mesh, obj=obj)
        render.apply_plan(target, plan)
        props.plan_json = json.dumps(plan.to_dict())
        if target != context.scene:
            copy_settings(props, target.urushi.capture)  # the panel shows the same settings there
        self.report({'INFO'}, f"Capture scene '{target.name}' built: {built.object.name}, {plan.samples} spp, "
                              f"{plan.glossy_bounces} glossy bounces")
