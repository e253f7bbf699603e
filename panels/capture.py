"""Panel "Capture Scene & Curved Fit" (workflow step 6, paper §6): scene, simulation plan, fit, result."""

from __future__ import annotations

import json

import bpy

from ._format import num, plus_minus, with_unit
from ._widgets import SidebarSection, path_field, plot_preview, prop_column, result_box, section, value_rows


def _draw_plan(layout: bpy.types.UILayout, plan_json: str) -> None:
    if not plan_json:
        layout.label(text="Build the scene or run a fit", icon='INFO')
        return
    plan = json.loads(plan_json)
    value_rows(layout, (
        ("Bounces", f"glossy {plan['glossy_bounces']}, diffuse {plan['diffuse_bounces']}"),
        ("Samples", f"{plan['samples']} per pixel"),
        ("Filter", f"{plan['pixel_filter']} {plan['filter_width_px']:g} px"),
        ("Border", "whole frame" if not plan['border_px'] else f"{plan['border_px']} px"),
        ("Light Radius", with_unit(1000 * plan['light_radius_m'], "mm", 3)),
    ))
    body = section(layout, "urushi_capture_plan_reasons", "Why These Settings")
    if body is not None:
        for key, reason in plan["reasons"].items():
            body.label(text=f"{key}: {reason}")


def _switch_button(layout: bpy.types.UILayout, scene: bpy.types.Scene, text: str, icon: str) -> None:
    """A button that shows ``scene`` in the window (Blender's own ``wm.context_set_id``)."""
    op = layout.operator("wm.context_set_id", text=text, icon=icon)
    op.data_path, op.value = "window.scene", scene.name


def _draw_capture_scene(layout: bpy.types.UILayout, scene: bpy.types.Scene) -> None:
    """Which scene and object are the capture (it never lives in the user's scene), and a way there and back."""
    from ..addon import scenes

    target = scenes.find_capture_scene(scene)
    if target is None:
        layout.label(text="Built in a scene of its own; yours stays as it is", icon='INFO')
        return
    obj = scenes.capture_object(target)
    value_rows(layout, (("Capture Scene", target.name),
                        ("Object", obj.name if obj is not None else "none: build again")))
    if target != scene:
        _switch_button(layout, target, "Show Capture Scene", 'SCENE_DATA')
    elif (source := scenes.source_scene(target)) is not None:
        _switch_button(layout, source, f"Back to {source.name}", 'LOOP_BACK')


class URUSHI_PT_capture(SidebarSection, bpy.types.Panel):
    """Capture scene and roughness fit to a photo of a curved object"""

    bl_idname = "URUSHI_PT_capture"
    bl_label = "Capture Scene & Curved Fit"
    bl_order = 6

    def draw(self, context: bpy.types.Context) -> None:
        props = context.scene.urushi.capture
        layout = self.layout
        col = prop_column(layout)
        col.prop(props, "preset")
        if props.preset == "CUSTOM":
            for name in ("camera_distance", "camera_tilt", "light_distance", "light_tilt"):
                col.prop(props, name)
        col.prop(props, "light_radius")
        col.prop(props, "deg_per_px", text="Degrees per Pixel")
        col.prop(props, "width")
        col.prop(props, "height")
        col = prop_column(layout)
        path_field(col, props, "capture", "mesh_path")
        col.prop(props, "mesh_units")
        col.prop(props, "object")
        layout.operator("urushi.build_capture_scene", icon='SCENE_DATA')
        _draw_capture_scene(layout, context.scene)
        body = section(layout, "urushi_capture_plan", "Simulation Plan", default_closed=not props.plan_json)
        if body is not None:
            _draw_plan(body, props.plan_json)

        body = section(layout, "urushi_capture_fit", "Curved Fit Settings")
        if body is not None:
            path_field(body, props, "capture", "hdr_path")
            for name in ("method", "amplitude", "profile", "ior", "noise_target"):
                body.prop(props, name)
        if props.running:
            layout.prop(props, "progress", text=props.status or "Fitting")
            layout.label(text="Esc cancels", icon='INFO')
        else:
            layout.operator("urushi.fit_curved", icon='PLAY')
        if props.has_result:
            box = result_box(layout, "Result (m, R dimensionless)", (
                ("m", plus_minus(props.m, props.m_stderr, 5)),
                ("R", f"{num(props.R)} (eq. 13)"),
                ("Renders", f"{props.renders} in {with_unit(props.seconds, 's', 3)}"),
            ))
            plot_preview(box, props.plot_image, "Profile and Fit")
        elif props.status:
            layout.label(text=props.status)
