"""Operators "Publish as Assets" and "Register Asset Library": the scene's samples in the Asset Browser."""

from __future__ import annotations

import os

import bpy
from bpy_extras.io_utils import ExportHelper


def _asset_folder(context: bpy.types.Context) -> str:
    """The asset folder set in Urushi's preferences ("" when unset or not installed as an add-on)."""
    from ..addon.preferences import UrushiPreferences

    addon = context.preferences.addons.get(UrushiPreferences.bl_idname)
    return bpy.path.abspath(addon.preferences.asset_folder) if addon and addon.preferences else ""


class URUSHI_OT_library_publish(bpy.types.Operator, ExportHelper):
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
    builder: bpy.props.EnumProperty(name="Builder", default="cook-torrance", items=[
        ("cook-torrance", "Cook–Torrance (Beckmann)", "Cycles: eq. 14; EEVEE and exporters read its Principled twin"),
        ("principled", "Principled (GGX-matched)", "Cycles and EEVEE: Principled BSDF, GGX matched to m"),
    ])

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        if len(context.scene.urushi.library) == 0:
            cls.poll_message_set("The library is empty: add samples or Load Paper Presets")
            return False
        return True

    def invoke(self, context: bpy.types.Context, event) -> set[str]:
        folder = _asset_folder(context)
        if folder:
            self.filepath = os.path.join(folder, "Urushi Measured.blend")
            context.window_manager.fileselect_add(self)
            return {'RUNNING_MODAL'}
        return super().invoke(context, event)

    def execute(self, context: bpy.types.Context) -> set[str]:
        from ..addon import assets, library
        from ..core.calibration import library as core_library
        from ..core.util.errors import UrushiInputError

        scene = context.scene
        try:
            lib = library.library_from_scene(scene)
            if self.include_presets:
                lib = core_library.merge(core_library.presets(), lib).library
            result = assets.publish(lib, bpy.path.abspath(self.filepath), builder=self.builder,
                                    calibration=library.calibration_from_scene(scene))
        except (UrushiInputError, OSError, RuntimeError) as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        for name, reason in result.skipped:
            self.report({'WARNING'}, f"{name} skipped: {reason}")
        where = ""
        if self.register_library:
            where = f"; asset library {assets.register_library(result.out.parent)!r}"
        self.report({'INFO'}, f"Published {len(result.assets)} assets to {result.out}{where}")
        return {'FINISHED'}


class URUSHI_OT_register_asset_library(bpy.types.Operator):
    """Add the folder of a published asset .blend to Preferences ▸ File Paths ▸ Asset Libraries, so the Asset Browser shows it"""

    bl_idname = "urushi.register_asset_library"
    bl_label = "Register Asset Library"
    bl_options = {'REGISTER'}

    directory: bpy.props.StringProperty(name="Folder", subtype='DIR_PATH')

    def invoke(self, context: bpy.types.Context, event) -> set[str]:
        if self.directory:   # the preferences' button: one click
            return self.execute(context)
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}

    def execute(self, context: bpy.types.Context) -> set[str]:
        from ..addon import assets

        folder = bpy.path.abspath(self.directory)
        if not os.path.isdir(folder):
            self.report({'ERROR'}, f"{folder!r} is not a folder; pick the folder of the published .blend")
            return {'CANCELLED'}
        self.report({'INFO'}, f"Asset library {assets.register_library(folder)!r}: {folder}")
        return {'FINISHED'}
