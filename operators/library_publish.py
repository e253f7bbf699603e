"""Operators "Publish as Assets" and "Register Asset Library": the scene's samples in the Asset Browser."""

from __future__ import annotations

import os

import bpy
from bpy_extras.io_utils import ExportHelper

from ..addon.material_props import BUILDER_ITEMS
from ._base import UrushiOperator


def _asset_folder(context: bpy.types.Context) -> str:
    """The asset folder set in Urushi's preferences ("" when unset or not installed as an add-on)."""
    from ..addon.preferences import UrushiPreferences

    addon = context.preferences.addons.get(UrushiPreferences.bl_idname)
    return bpy.path.abspath(addon.preferences.asset_folder) if addon and addon.preferences else ""


class URUSHI_OT_library_publish(UrushiOperator, bpy.types.Operator, ExportHelper):
    """Write every sample of the scene's library (and optionally the paper's presets) as material assets with previews into a .blend asset library"""

    bl_idname = "urushi.library_publish"
    bl_label = "Publish as Assets"
    bl_options = {'REGISTER'}  # writes files, leaves the open file unchanged

    filename_ext = ".blend"
    filter_glob: bpy.props.StringProperty(default="*.blend", options={'HIDDEN'})
    include_presets: bpy.props.BoolProperty(name="Include Paper Presets", default=False,
                                            description="Also publish the paper's samples")
    register_library: bpy.props.BoolProperty(name="Register Asset Library", default=True,
                                             description="Add the folder to Preferences ▸ File Paths ▸ Asset Libraries")
    builder: bpy.props.EnumProperty(name="Builder", default="cook-torrance", items=BUILDER_ITEMS)

    @classmethod
    def unavailable(cls, context: bpy.types.Context) -> str | None:
        from ..addon import scenes

        if len(context.scene.urushi.library) == 0:
            return "The library is empty: add samples or Load Paper Presets"
        return scenes.preview_rendering()   # the previews render in a new Cycles scene

    def invoke(self, context: bpy.types.Context, event) -> set[str]:
        folder = _asset_folder(context)
        if folder:
            self.filepath = os.path.join(folder, "Urushi Measured.blend")
            context.window_manager.fileselect_add(self)
            return {'RUNNING_MODAL'}
        return super().invoke(context, event)

    def run(self, context: bpy.types.Context) -> None:
        from ..addon import assets, library
        from ..core.calibration import library as core_library

        scene = context.scene
        lib = library.library_from_scene(scene)
        if self.include_presets:
            lib = core_library.merge(core_library.presets(), lib).library
        calibration = library.calibration_from_scene(scene)
        result = assets.publish(lib, bpy.path.abspath(self.filepath), builder=self.builder, calibration=calibration,
                                calibration_label="scene calibration" if calibration.source == "fit" else "paper")
        for name, reason in result.skipped:
            self.report({'WARNING'}, f"{name} skipped: {reason}")
        where = ""
        if self.register_library:
            where = f"; asset library {assets.register_library(result.out.parent)!r}"
        self.report({'INFO'}, f"Published {len(result.assets)} assets to {result.out}{where}")


class URUSHI_OT_register_asset_library(UrushiOperator, bpy.types.Operator):
    """Add the folder of a published asset .blend to Preferences ▸ File Paths ▸ Asset Libraries, so the Asset Browser shows it"""

    bl_idname = "urushi.register_asset_library"
    bl_label = "Register Asset Library"
    bl_options = {'REGISTER'}  # changes the preferences, not the file

    directory: bpy.props.StringProperty(name="Folder", subtype='DIR_PATH')

    def invoke(self, context: bpy.types.Context, event) -> set[str]:
        if self.directory:   # the preferences' button: one click
            return self.execute(context)
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}

    def run(self, context: bpy.types.Context) -> None:
        from ..addon import assets
        from ..core.util.errors import UrushiInputError

        folder = bpy.path.abspath(self.directory)
        if not os.path.isdir(folder):
            raise UrushiInputError(f"{folder!r} is not a folder; pick the folder of the published .blend")
        self.report({'INFO'}, f"Asset library {assets.register_library(folder)!r}: {folder}")
