"""Panel "Campaign": a measurement campaign file, its steps with their status, Run (``urushi batch``)."""

from __future__ import annotations

import bpy

from ._widgets import SidebarSection, prop_column

_STATUS_ICONS = {"done": 'CHECKMARK', "failed": 'ERROR', "blocked": 'CANCEL', "pending": 'TIME'}


class URUSHI_UL_campaign_steps(bpy.types.UIList):
    """Rows of the step table: step, kind, status (the error is the row's tooltip in batch.json)."""

    bl_idname = "URUSHI_UL_campaign_steps"

    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index=0):  # noqa: D102
        split = layout.split(factor=0.62, align=True)
        split.label(text=item.step_id, icon=_STATUS_ICONS.get(item.status, 'DOT'))
        split.label(text=item.status)


class URUSHI_PT_campaign(SidebarSection, bpy.types.Panel):
    """A whole measurement campaign from one file: library, calibration and report (docs/campaign.md)"""

    bl_idname = "URUSHI_PT_campaign"
    bl_label = "Campaign"
    bl_order = 7
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context: bpy.types.Context) -> None:
        props = context.scene.urushi.campaign
        layout = self.layout
        col = prop_column(layout)
        row = col.row(align=True)
        row.prop(props, "filepath", text="File")
        row.operator("urushi.campaign_open", text="", icon='FILEBROWSER')
        col.prop(props, "output_dir", text="Output")
        col.prop(props, "jobs")
        col.prop(props, "retry_failed")
        if props.steps:
            layout.template_list("URUSHI_UL_campaign_steps", "", props, "steps", props, "steps_index", rows=5)
            if 0 <= props.steps_index < len(props.steps) and props.steps[props.steps_index].error:
                layout.label(text=props.steps[props.steps_index].error, icon='ERROR')
        layout.operator("urushi.campaign_run", icon='PLAY')
        if props.status:
            layout.label(text=props.status, icon='INFO')
