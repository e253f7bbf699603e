"""Panel "Calibration & Library": the sample list, the R–m calibration and its plot (UI only).

Workflow order: the list and its buttons, the active sample, Calibrate, the calibration with its
plot, then Apply Sample to Selected.
"""

from __future__ import annotations

import bpy

from ..addon import library
from ._format import ABSENT, num, plus_minus
from ._widgets import SidebarSection, plot_preview, prop_column, result_box, section

_SOURCE_ICONS = {"from the paper": 'FILE_TEXT', "synthetic": 'EXPERIMENTAL'}


class URUSHI_UL_samples(bpy.types.UIList):
    """Rows of the sample library: name, R and m (dimensionless), whether it is calibrated on."""

    bl_idname = "URUSHI_UL_samples"

    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index=0):  # noqa: D102
        split = layout.split(factor=0.4, align=True)  # the numbers need ~7 characters each at 292 px
        split.prop(item, "name", text="", emboss=False, icon=_SOURCE_ICONS.get(item.source, 'DOT'))
        row = split.row(align=True)
        row.label(text=num(item.R, 3) if item.has_R else ABSENT)
        row.label(text=num(item.m, 3) if item.has_m else ABSENT)
        if not item.use_in_calibration:
            row.label(text="", icon='X')


def _optional(col: bpy.types.UILayout, item, key: str, label: str, stderr: bool = False) -> None:
    """``[x] value ± error`` when the sample has ``key``, else ``[ ] label —``."""
    row = col.row(align=True)
    row.use_property_split = False
    row.prop(item, f"has_{key}", text="")
    if not getattr(item, f"has_{key}"):
        row.label(text=f"{label} {ABSENT}")
        return
    row.prop(item, key, text=label)
    if stderr:
        row.prop(item, f"{key}_stderr", text="±")


class URUSHI_PT_library(SidebarSection, bpy.types.Panel):
    """Sample library and the R–m calibration (paper §5, eq. 13)"""

    bl_idname = "URUSHI_PT_library"
    bl_label = "Calibration & Library"
    bl_order = 4

    def draw(self, context: bpy.types.Context) -> None:
        layout = self.layout
        props = context.scene.urushi
        layout.label(text="Samples: name, R, m (dimensionless)")
        row = layout.row()
        row.template_list("URUSHI_UL_samples", "", props, "library", props, "library_index", rows=4)
        col = row.column(align=True)
        col.operator("urushi.library_add", text="", icon='ADD')
        col.operator("urushi.library_remove", text="", icon='REMOVE')
        col.operator("urushi.library_duplicate", text="", icon='DUPLICATE')
        col.separator()
        col.operator("urushi.library_import", text="", icon='IMPORT')
        col.operator("urushi.library_export", text="", icon='EXPORT')
        layout.operator("urushi.library_load_presets", icon='FILE_TEXT')
        item = library.active_sample(context.scene)
        if item is not None:
            body = section(layout, "urushi_library_sample", "Active Sample")
            if body is not None:
                self._draw_sample(body, item)
        col = prop_column(layout)
        col.prop(props.calibration, "method")
        layout.operator("urushi.calibrate", icon='GRAPH')
        self._draw_calibration(layout, props.calibration)
        layout.operator("urushi.library_apply", icon='MATERIAL')
        layout.operator("urushi.library_publish", icon='ASSET_MANAGER')

    @staticmethod
    def _draw_sample(col: bpy.types.UILayout, item) -> None:
        sub = col.column(align=True)
        sub.prop(item, "name")
        sub.prop(item, "kind")
        sub.prop(item, "source")
        sub = col.column(align=True)
        _optional(sub, item, "R", "R", stderr=True)
        _optional(sub, item, "m", "m", stderr=True)
        _optional(sub, item, "ior", "IOR")
        _optional(sub, item, "color", "Base Color")
        col.prop(item, "use_in_calibration")
        col.prop(item, "notes")

    @staticmethod
    def _draw_calibration(layout: bpy.types.UILayout, cal) -> None:
        if not cal.valid:
            box = layout.box()
            box.label(text="Not calibrated yet; the paper's", icon='INFO')
            box.label(text="m = −0.0023 + 0.0831·R is used")
            return
        errors = cal.intervals_available
        rows = [("Fit", "m = c0 + c1·R (eq. 13)"),
                ("c0", plus_minus(cal.c0, cal.c0_stderr if errors else None, 4)),
                ("c1", plus_minus(cal.c1, cal.c1_stderr if errors else None, 4))]
        if errors:
            rows.append(("Residual SD", num(cal.residual_sd, 3)))
        rows += [("r, r²", f"{num(cal.r)}, {num(cal.r2)}"),
                 ("Samples", f"{cal.n}"),
                 ("R Range", f"{num(cal.R_min, 3)} … {num(cal.R_max, 3)}")]
        box = result_box(layout, "Calibration (all dimensionless)", rows)
        if not errors:
            box.label(text="No standard errors: " + cal.note.split(";")[0][:40], icon='INFO')
        plot_preview(box, cal.plot, "R–m Plot (Fig. 14)")


classes: tuple[type, ...] = (URUSHI_UL_samples, URUSHI_PT_library)
