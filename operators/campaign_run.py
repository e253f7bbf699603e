"""Operator "Run Campaign": ``urushi batch`` from the panel, modal with progress and Esc, then the
campaign's library and calibration in the scene."""

from __future__ import annotations

from pathlib import Path

import bpy

from ..addon import jobs
from ..core.util.progress import ProgressCallback
from ._job import JobOperator


class URUSHI_OT_campaign_run(JobOperator, bpy.types.Operator):
    """Run every step of the campaign that is not done yet (Esc cancels: finished steps are kept), then load its library and calibration"""

    bl_idname = "urushi.campaign_run"
    bl_label = "Run Campaign"

    @classmethod
    def unavailable(cls, context: bpy.types.Context) -> str | None:
        props = context.scene.urushi.campaign
        if not props.filepath:
            return "Open a campaign file first"
        if not props.output_dir:
            return "Choose an output folder"
        return None

    def prepare(self, context: bpy.types.Context) -> jobs.Work:
        from ..core.campaign.batch import run_campaign

        props = context.scene.urushi.campaign
        path, out = bpy.path.abspath(props.filepath), bpy.path.abspath(props.output_dir)
        options = dict(jobs=props.jobs or None, retry_failed=props.retry_failed)
        self._out = out

        def work(progress: ProgressCallback, on_main: jobs.OnMain):
            # No bpy in here: steps are `blender -b -c urushi` processes started by core.
            return run_campaign(path, out, progress=progress, **options)

        return work

    def on_progress(self, context: bpy.types.Context, fraction: float, message: str) -> None:
        context.scene.urushi.campaign.status = message

    def apply(self, context: bpy.types.Context, result) -> None:
        from ..addon import library
        from ..addon.campaign_props import fill_steps
        from ..core.calibration import library as core_library, regression
        from ..core.campaign.batch import campaign_table

        props = context.scene.urushi.campaign
        fill_steps(props, campaign_table(result.campaign, self._out))
        props.status = f"{result.done} done, {result.failed} failed, {result.blocked} blocked ({result.reused} reused)"
        if result.library:
            merged = library.merge_into_scene(context.scene, core_library.load(result.library))
            self.report({'INFO'}, f"Library: {len(merged.added)} new samples from {Path(result.library).name}")
        if result.calibration:
            library.calibration_to_scene(context.scene, regression.Calibration.load(result.calibration))
        for step_id, error in result.failures:
            self.report({'WARNING'}, f"{step_id}: {error}")
        self.report({'INFO'}, f"Campaign: {props.status}; report: {result.report}")
