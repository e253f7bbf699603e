"""Operator "Choose File": a file browser that shows only the files a panel field can read.

Blender's own browse button of a ``FILE_PATH`` property shows every file; the panels draw their
path fields as text plus this operator's button (panels/_widgets.path_field), which filters by
the field's file types (addon/file_types.py).
"""

from __future__ import annotations

import bpy

from ..addon import file_types
from ._base import UrushiOperator

#: "group.property" of ``scene.urushi`` → the file types that field takes.
FIELDS: dict[str, tuple[str, ...]] = {
    "roughness.filepath": file_types.HEIGHT_MAP,
    "fit_flat.filepath": file_types.HDR_IMAGE,
    "capture.hdr_path": file_types.HDR_IMAGE,
    "capture.mesh_path": file_types.MESH,
    "material.library_path": file_types.LIBRARY,
    "material.calibration_path": file_types.CALIBRATION,
    "material.spectrum_path": file_types.SPECTRUM,
}


class URUSHI_OT_choose_file(UrushiOperator, bpy.types.Operator):
    """Choose the file for this field (only the file types it reads are shown)"""

    bl_idname = "urushi.choose_file"
    bl_label = "Choose File"
    bl_options = {'REGISTER', 'UNDO', 'INTERNAL'}  # a panel button, not a command of its own

    field: bpy.props.EnumProperty(name="Field", items=[(key, key, "") for key in FIELDS],
                                  options={'HIDDEN', 'SKIP_SAVE'})
    filepath: bpy.props.StringProperty(subtype='FILE_PATH', options={'SKIP_SAVE'})
    filter_glob: bpy.props.StringProperty(options={'HIDDEN', 'SKIP_SAVE'})

    def _owner(self, context: bpy.types.Context) -> tuple[bpy.types.bpy_struct, str]:
        group, attr = self.field.split(".")
        return getattr(context.scene.urushi, group), attr

    def invoke(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        owner, attr = self._owner(context)
        self.filepath = getattr(owner, attr)
        self.filter_glob = file_types.glob(FIELDS[self.field])
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}

    def run(self, context: bpy.types.Context) -> None:
        owner, attr = self._owner(context)
        setattr(owner, attr, self.filepath)
