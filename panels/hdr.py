"""Sidebar section "HDR Merge": the bracket and white-reference files, settings and the last result."""

from __future__ import annotations

import os

import bpy

from ._format import ESTIMATOR_NAMES, seconds, triple, with_unit
from ._widgets import LABEL_FACTOR, SidebarSection, prop_column, result_box, section

#: Share of a file row taken by the file name (then exposure time, then saturation).
_NAME_FACTOR = 0.5


class URUSHI_MT_hdr_estimator(bpy.types.Menu):
    """The HDR estimators under readable names"""

    bl_idname = "URUSHI_MT_hdr_estimator"
    bl_label = "Estimator"

    def draw(self, context: bpy.types.Context) -> None:
        props = context.scene.urushi.hdr
        for key, name in ESTIMATOR_NAMES.items():
            self.layout.prop_enum(props, "estimator", key, text=name)


def _draw_files(layout: bpy.types.UILayout, items, role: str, title: str, show_result: bool) -> None:
    box = layout.box()
    header = box.row(align=True)
    header.label(text=f"{title}: {len(items)} file{'' if len(items) == 1 else 's'}")
    header.operator("urushi.hdr_add_files", text="", icon='FILEBROWSER').role = role
    header.operator("urushi.hdr_clear_files", text="", icon='X').role = role
    col = box.column(align=True)
    if show_result and items:
        split = col.split(factor=_NAME_FACTOR, align=True)
        split.label(text="File")
        values = split.row(align=True)
        values.label(text="Time")
        if role == 'BRACKET':
            values.label(text="Sat.")
    for item in items:
        split = col.split(factor=_NAME_FACTOR, align=True)
        split.label(text=os.path.splitext(item.name)[0])
        values = split.row(align=True)
        if item.exposure_override_s > 0:
            values.label(text=f"{seconds(item.exposure_override_s)} (set)")
        elif show_result and item.exposure_s > 0:
            values.label(text=seconds(item.exposure_s))
        else:
            values.label(text="EXIF time")
        if role == 'BRACKET' and show_result:
            values.label(text=f"{item.saturated_percent:.1f} %")


def _draw_overrides(layout: bpy.types.UILayout, props) -> None:
    layout.label(text="0 s = the file's EXIF time")
    col = layout.column(align=True)
    col.use_property_split = False
    for item in list(props.frames) + list(props.white_frames):
        split = col.split(factor=_NAME_FACTOR, align=True)
        split.label(text=item.name)
        split.prop(item, "exposure_override_s", text="")


class URUSHI_PT_hdr(SidebarSection, bpy.types.Panel):
    """HDR merge of a RAW bracket, normalised by a white reference (paper §4.2)"""

    bl_idname = "URUSHI_PT_hdr"
    bl_label = "HDR Merge"
    bl_order = 2

    def draw(self, context: bpy.types.Context) -> None:
        props = context.scene.urushi.hdr
        layout = self.layout
        _draw_files(layout, props.frames, 'BRACKET', "Bracket", props.has_result)
        _draw_files(layout, props.white_frames, 'WHITE', "White Reference", props.has_result)
        if len(props.frames) + len(props.white_frames):
            body = section(layout, "urushi_hdr_overrides", "Exposure Overrides")
            if body is not None:
                _draw_overrides(body, props)
        split = layout.split(factor=LABEL_FACTOR)
        label = split.row()
        label.alignment = 'RIGHT'
        label.label(text="Estimator")
        split.menu(URUSHI_MT_hdr_estimator.bl_idname, text=ESTIMATOR_NAMES.get(props.estimator, props.estimator))
        body = section(layout, "urushi_hdr_settings", "Settings")
        if body is not None:
            col = body.column(align=True)
            col.prop(props, "clip_fraction", text="Clip Fraction (× White)")
            col.prop(props, "white_region", text="White Region")
            body.prop(props, "use_estimated_ratios")
        prop_column(layout).prop(props, "output_path")
        layout.operator("urushi.merge_hdr", icon='IMAGE_RGB_ALPHA')
        if not props.has_result:
            return
        rows = [("Clipped", f"{with_unit(props.clipped_percent, '%', 3)} ({props.clipped_pixels} px)")]
        if props.has_white:
            rows.append(("White", triple(props.white_factor, 4, "DN/s")))
            rows.append(("Values", "relative to white"))
        else:
            rows.append(("Values", props.unit))
        if props.image is not None:
            rows.append(("Image", f"{props.image.name}, {props.image.size[0]} × {props.image.size[1]} px"))
        result_box(layout, "Result", rows)


classes: tuple[type, ...] = (URUSHI_MT_hdr_estimator, URUSHI_PT_hdr)
