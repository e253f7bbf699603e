"""Sidebar section "Roughness R (Height Map)": the height map, its settings, R and its previews."""

from __future__ import annotations

import bpy

from ..addon.roughness_props import unit_fields
from ._format import num, with_unit
from ._widgets import SidebarSection, path_field, preview_strip, prop_column, result_box, section

#: (image property suffix, title) of the previews drawn under the result (side by side: short titles).
_PREVIEWS = (("deviation", "Height (µm)"), ("normals", "Normals"), ("shaded", "Lit at 45°"))


class URUSHI_PT_roughness(SidebarSection, bpy.types.Panel):
    """Roughness R from a laser height map (paper §3)"""

    bl_idname = "URUSHI_PT_roughness"
    bl_label = "Roughness R (Height Map)"
    bl_order = 1

    def draw(self, context: bpy.types.Context) -> None:
        props = context.scene.urushi.roughness
        layout = self.layout
        col = prop_column(layout)
        path_field(col, props, "roughness", "filepath")
        fields = unit_fields(props.filepath)   # none where the file carries its units (x3p, instruments)
        for name in fields:
            if name == "pitch_y_um":
                col.prop(props, name, text="Y (µm)")
            else:
                col.prop(props, name)
        if not fields:
            col.label(text="Units and Pitch: From the File", icon='INFO')
        col = prop_column(layout)
        col.prop(props, "sample_name")
        body = section(layout, "urushi_roughness_settings", "Settings")
        if body is not None:
            self._draw_settings(body, props)
        layout.operator("urushi.measure_roughness", icon='FILEBROWSER')
        if not props.has_result:
            return
        box = result_box(layout, "Result (R, Sdq dimensionless)", (
            ("R", f"{num(props.R)} (σ of normals)"),
            ("asin R", with_unit(props.asin_R_deg, "°")),
            ("Sdq", f"{num(props.Sdq)} (RMS gradient)"),
            ("Sq", with_unit(props.Sq_nm, "nm")),
            ("Normals", f"{props.n_valid}"),
            ("R_u / R_v", f"{num(props.R_u)} / {num(props.R_v)} at {with_unit(props.anisotropy_angle_deg, '°', 3)}"),
            ("R Tie Range", f"{num(props.R_tie_low)} – {num(props.R_tie_high)} ({props.R_tie_choice or 'no tie'})"),
            ("Noise σz", with_unit(props.noise_sigma_nm, "nm", 3)),
            ("R Floor", f"{num(props.R_noise_floor, 3)} (from noise)"),
            ("R Corrected", f"{num(props.R_noise_corrected)} (estimate)"),
        ), props.warnings)
        preview_strip(box, [(getattr(props, f"preview_{key}"), title) for key, title in _PREVIEWS])

    @staticmethod
    def _draw_settings(col: bpy.types.UILayout, props) -> None:
        col.prop(props, "detrend")
        if props.detrend == "poly":
            col.prop(props, "poly_degree")
        elif props.detrend == "moving-average":
            col.prop(props, "window_points")
        elif props.detrend == "gaussian":
            col.prop(props, "cutoff_um")
        if props.detrend in ("moving-average", "gaussian"):
            col.prop(props, "border")
        col.prop(props, "normals")
        if props.normals == "pca":
            col.prop(props, "k", text="Neighbours k")
        col.prop(props, "use_crop")
        if props.use_crop:
            sub = col.column(align=True)
            sub.label(text="Crop (Grid Points)")
            for name, text in (("crop_x", "First Column"), ("crop_y", "First Row"), ("crop_w", "Width"),
                               ("crop_h", "Height")):
                sub.prop(props, name, text=text)
        col.prop(props, "use_region")
        if props.use_region:
            sub = col.column(align=True)
            for name, text in (("region_x", "Region X0 (points)"), ("region_y", "Y0"), ("region_w", "Width"),
                               ("region_h", "Height")):
                sub.prop(props, name, text=text)
