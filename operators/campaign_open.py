"""Operator "Open Campaign": read a campaign file and list its steps (with an earlier run's status)."""

from __future__ import annotations

import bpy
from bpy_extras.io_utils import ImportHelper

from ._base import UrushiOperator


class URUSHI_OT_campaign_open(UrushiOperator, bpy.types.Operator, ImportHelper):
    """Read a measurement campaign (.toml) and list its steps; an earlier run's output folder shows their status"""

    bl_idname = "urushi.campaign_open"
    bl_label = "Open Campaign"

    filename_ext = ".toml"
    filter_glob: bpy.props.StringProperty(default="*.toml", options={'HIDDEN'})

    def invoke(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        if self.filepath:  # given by a script or a drop
            return self.execute(context)
        return ImportHelper.invoke(self, context, event)

    def run(self, context: bpy.types.Context) -> None:
        from ..addon.campaign_props import fill_steps
        from ..core.campaign.batch import campaign_table

        props = context.scene.urushi.campaign
        props.filepath = self.filepath
        out = bpy.path.abspath(props.output_dir) if props.output_dir else None
        rows = campaign_table(self.filepath, out)
        fill_steps(props, rows)
        samples = len({r["sample"] for r in rows})
        props.status = f"{samples} samples, {len(rows)} steps"
        self.report({'INFO'}, f"Campaign: {props.status}")
