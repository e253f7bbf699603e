"""Measured-material UI: the Material tab of the Properties editor and the Urushi sidebar section."""

from __future__ import annotations

import os

import bpy

from ._format import num, triple
from ._widgets import LABEL_FACTOR, SidebarSection, path_field, plot_preview, prop_column, value_rows, warning_lines

#: (provenance key, label, note) of the numbers shown; all are dimensionless (said once, in the heading).
_NUMBERS = (
    ("m", "m", "Beckmann"),
    ("m_v", "m_v", "Beckmann along v; m is m_u"),
    ("R", "R", "σ of normals"),
    ("alpha", "Cycles α", ""),
    ("roughness_input", "Roughness", "√α"),
    ("export_roughness", "Export", "GGX roughness, glTF/USD"),
    ("ggx_k", "GGX k", "α_GGX / m"),
    ("ior", "IOR", ""),
    ("F0", "F0", "at 0°"),
)


def _built(date: str) -> str:
    """``2026-12-13T06:43:41+00:00`` → ``2026-12-13 06:43 UTC`` (provenance dates are UTC)."""
    return f"{date[:16].replace('T', ' ')} UTC" if len(date) >= 16 else date or "?"


def draw_provenance(layout: bpy.types.UILayout, material: bpy.types.Material) -> None:
    """Read-only provenance of a Urushi material as ``label | value`` rows, with units."""
    from ..addon.materials import BUILDER_INFO, material_provenance

    prov = material_provenance(material)
    builder = str(prov.get("builder", "?"))
    value_rows(layout, (("Builder", BUILDER_INFO.get(builder, (builder,))[0]),
                        ("Made By", str(prov.get("made_by", "?"))),
                        ("Blender", str(prov.get("blender", "?")))))
    layout.label(text="Values (dimensionless)")
    rows = []
    for key, label, note in _NUMBERS:
        value = prov.get(key)
        if value is not None:
            rows.append((label, f"{num(value)} ({note})" if note else num(value)))
    if prov.get("m_v") is not None:  # anisotropic: the angle of u, in degrees
        rows.append(("Angle", f"{num(prov.get('anisotropy_angle_deg', 0.0))}° (u from the scan's +x)"))
    value_rows(layout, rows)
    rows = []
    if prov.get("calibration"):
        rows.append(("Calibration", str(prov["calibration"])))
    if prov.get("sample"):
        rows.append(("Sample", str(prov["sample"])))
    rows.append(("Built", _built(str(prov.get("date", "")))))
    rows += [("Source", os.path.basename(path)) for path in prov.get("source_files", [])]
    value_rows(layout, rows)
    if prov.get("warnings"):   # stored with the material: clamping, extrapolation, float32, 4.2 mirror
        layout.label(text="Warnings")
        warning_lines(layout, " | ".join(prov["warnings"]))


class URUSHI_PT_material_properties(bpy.types.Panel):
    """Provenance of a measured material; rebuild it or switch its builder"""

    bl_idname = "URUSHI_PT_material_properties"
    bl_label = "Urushi Measured Material"
    bl_space_type = 'PROPERTIES'
    bl_region_type = 'WINDOW'
    bl_context = "material"

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        from ..addon.materials import is_urushi_material

        # Only on Urushi's materials: every other material would show an empty panel.
        return is_urushi_material(getattr(context, "material", None))

    def draw(self, context: bpy.types.Context) -> None:
        layout = self.layout
        mat = context.material
        draw_provenance(layout, mat)
        row = layout.row(align=True)
        row.operator("urushi.rebuild_material", text="Rebuild", icon='FILE_REFRESH').builder = 'KEEP'
        row.operator("urushi.rebuild_material", text="Cook–Torrance").builder = 'cook-torrance'
        row.operator("urushi.rebuild_material", text="Principled").builder = 'principled'


class URUSHI_PT_material(SidebarSection, bpy.types.Panel):
    """Create a measured material from m, R or a library sample (paper §6.1)"""

    bl_idname = "URUSHI_PT_material"
    bl_label = "Measured Material"
    bl_order = 5

    def draw(self, context: bpy.types.Context) -> None:
        props = context.scene.urushi.material
        layout = self.layout
        layout.row().prop(props, "source", expand=True)
        layout.label(text="m, R and IOR are dimensionless")
        col = prop_column(layout)
        if props.source == 'M':
            col.prop(props, "m")
            col.prop(props, "m_v")  # anisotropic when > 0 (docs/materials.md)
            if props.m_v > 0.0:
                col.prop(props, "anisotropy_angle")
        elif props.source == 'R':
            col.prop(props, "R")
            path_field(col, props, "material", "calibration_path")
        else:
            if props.library_path or not len(context.scene.urushi.library):
                col.prop(props, "sample")  # a file's samples, or the paper's presets
            else:
                col.prop_search(props, "sample", context.scene.urushi, "library", icon='MATERIAL')
            path_field(col, props, "material", "library_path")
            path_field(col, props, "material", "calibration_path")
        col = prop_column(layout)
        col.prop(props, "builder")
        if props.source != 'SAMPLE':
            col.prop(props, "ior")
        col = prop_column(layout)
        path_field(col, props, "material", "spectrum_path")
        if props.spectrum_path:
            col.prop(props, "illuminant")
        else:
            col.prop(props, "base_color")
            value_rows(col, (("", triple(props.base_color, 3, "(linear RGB)")),), factor=LABEL_FACTOR)
        op = layout.operator("urushi.create_material", icon='MATERIAL')
        if props.source == 'M':  # the operator's own m_v starts at 0 on every call (SKIP_SAVE)
            op.m_v, op.anisotropy_angle = props.m_v, props.anisotropy_angle
        layout.operator("urushi.material_from_maps", icon='TEXTURE')
        obj = context.active_object
        if obj is not None and obj.active_material is not None:
            layout.operator("urushi.material_preview", icon='RENDER_STILL')
        image = props.preview_image
        if image is not None:
            plot_preview(layout, image, f"Preview ({image.size[0]} × {image.size[1]} px)")
