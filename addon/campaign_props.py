"""Settings and step table of the Campaign panel (``scene.urushi.campaign``, ``urushi batch``)."""

import bpy


class UrushiCampaignStep(bpy.types.PropertyGroup):
    """One row of the campaign's step table (core.campaign.batch.campaign_table)."""

    step_id: bpy.props.StringProperty(name="Step")
    sample: bpy.props.StringProperty(name="Sample")
    kind: bpy.props.StringProperty(name="Kind")
    status: bpy.props.StringProperty(name="Status", default="pending")
    error: bpy.props.StringProperty(name="Error")


class UrushiCampaignProperties(bpy.types.PropertyGroup):
    """A campaign file, where its outputs go, and its steps with their status."""

    filepath: bpy.props.StringProperty(name="Campaign File", subtype='FILE_PATH',
                                       description="The campaign TOML file (docs/campaign.md)")
    output_dir: bpy.props.StringProperty(name="Output Folder", subtype='DIR_PATH',
                                         description="New, or an earlier run's folder to resume it")
    jobs: bpy.props.IntProperty(name="Jobs", default=0, min=0, soft_max=16,
                                description="Steps at a time, each its own Blender process (0: the number of cores)")
    retry_failed: bpy.props.BoolProperty(name="Retry Failed", default=False,
                                         description="Run again the steps that failed before with unchanged inputs")
    steps: bpy.props.CollectionProperty(type=UrushiCampaignStep)
    steps_index: bpy.props.IntProperty(name="Active Step", default=-1)
    status: bpy.props.StringProperty(name="Status", default="")


classes: tuple[type, ...] = (UrushiCampaignStep, UrushiCampaignProperties)


def fill_steps(props: UrushiCampaignProperties, rows: list[dict[str, str]]) -> None:
    """Replace the step table with ``rows`` (dicts of core.campaign.batch.campaign_table)."""
    props.steps.clear()
    for row in rows:
        item = props.steps.add()
        item.step_id, item.sample, item.kind = row["id"], row["sample"], row["kind"]
        item.status, item.error = row["status"], row["error"]
