"""Sidebar section "Flat Fit (Beckmann m)": inputs, m ± σ, RMSE and the profile plot."""

from __future__ import annotations

import bpy

from ._format import model_name, num, plus_minus, with_unit
from ._widgets import SidebarSection, path_field, plot_preview, prop_column, result_box, section


def _white_normalized(context: bpy.types.Context, props) -> bool:
    """Whether the fitted image is the scene's last HDR merge, divided by a white reference."""
    hdr = context.scene.urushi.hdr
    if not (hdr.has_result and hdr.has_white):
        return False
    if props.source == 'IMAGE':
        return props.image is not None and props.image == hdr.image
    return bool(props.filepath) and bpy.path.abspath(props.filepath) == bpy.path.abspath(hdr.result_path)


class URUSHI_PT_fit_flat(SidebarSection, bpy.types.Panel):
    """Beckmann roughness m from an HDR image of a flat sample (paper §4.2)"""

    bl_idname = "URUSHI_PT_fit_flat"
    bl_label = "Flat Fit (Beckmann m)"
    bl_order = 3

    def draw(self, context: bpy.types.Context) -> None:
        props = context.scene.urushi.fit_flat
        layout = self.layout
        layout.row().prop(props, "source", expand=True)
        col = prop_column(layout)
        if props.source == 'FILE':
            path_field(col, props, "fit_flat", "filepath")
        else:
            col.prop(props, "image")
        col.prop(props, "deg_per_px", text="Degrees per Pixel")
        col.prop(props, "distance")
        col.prop(props, "light_radius")
        col = prop_column(layout)
        col.prop(props, "sample_name")
        body = section(layout, "urushi_fit_flat_settings", "Model & Settings")
        if body is not None:
            col = body.column(align=True)
            for name in ("model", "amplitude", "method", "channel"):
                col.prop(props, name)
            col = body.column(heading="Include", align=True)
            col.prop(props, "light_model")
            col.prop(props, "footprint")
            col.prop(props, "offset", text="Diffuse Offset")
        layout.operator("urushi.fit_flat", icon='IMAGE_DATA')
        if not props.has_result:
            return
        parameter = "Exponent" if props.result_model == "phong" else "m"
        rows = [("Model", model_name(props.result_model)),
                (parameter, plus_minus(props.m, props.m_stderr, 5))]
        if props.grid_i > 0:
            rows.append(("Paper Grid", f"m = 1/{props.grid_i}"))
        scale = "relative to white" if _white_normalized(context, props) else "image units"
        rows.append(("RMSE", f"{num(props.rmse, 3)} ({scale})"))
        rows.append(("Half Width", f"{props.hwhm_px:.2f} px = {with_unit(props.hwhm_px * props.deg_per_px, '°', 3)}"))
        if props.amplitude == "physical" and props.implied_f0 > 0:
            rows.append(("Implied F0", f"{num(props.implied_f0)} (fraction)"))
        box = result_box(layout, f"Result ({parameter} dimensionless)", rows, props.warnings)
        plot_preview(box, props.plot_image, "Profile and Fit (Fig. 13)")
