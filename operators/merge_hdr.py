"""Operators of the HDR workflow: add RAW files (bracket or white reference), clear them, and
"Merge HDR Bracket", which runs ``core.hdr.merge``, writes the EXR and loads it as a float image."""

from __future__ import annotations

import json
import os
from pathlib import Path

import bpy

from ..addon import file_types, jobs
from ..core.util.progress import ProgressCallback
from ._base import UrushiOperator
from ._job import JobOperator

_ROLE_ITEMS = [("BRACKET", "Bracket", "Frames of the sample"),
               ("WHITE", "White Reference", "Frames of the matte white standard")]


def _collection(props, role: str):
    return props.white_frames if role == 'WHITE' else props.frames


class URUSHI_OT_hdr_add_files(UrushiOperator, bpy.types.Operator):
    """Choose RAW files (several at once) for the bracket or the white reference"""

    bl_idname = "urushi.hdr_add_files"
    bl_label = "Add RAW Files"

    role: bpy.props.EnumProperty(name="Role", items=_ROLE_ITEMS, default='BRACKET')
    directory: bpy.props.StringProperty(subtype='DIR_PATH', options={'HIDDEN', 'SKIP_SAVE'})
    files: bpy.props.CollectionProperty(type=bpy.types.OperatorFileListElement, options={'HIDDEN', 'SKIP_SAVE'})
    filter_glob: bpy.props.StringProperty(default=file_types.glob(file_types.RAW), options={'HIDDEN'})

    def invoke(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        if any(f.name for f in self.files):  # dropped on the viewport (panels/menus.URUSHI_FH_raw)
            return self.execute(context)
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}

    def run(self, context: bpy.types.Context) -> None:
        from ..core.util.errors import UrushiInputError

        items = _collection(context.scene.urushi.hdr, self.role)
        known = {item.filepath for item in items}
        names = [f.name for f in self.files if f.name]
        if not names:
            raise UrushiInputError("No files chosen; select one or more RAW files")
        for name in names:
            path = os.path.join(bpy.path.abspath(self.directory), name)
            if path in known:
                continue
            item = items.add()
            item.name, item.filepath = name, path
        self.report({'INFO'}, f"{len(items)} file(s) in the {self.role.lower()} list")


class URUSHI_OT_hdr_clear_files(UrushiOperator, bpy.types.Operator):
    """Remove every file from the bracket or the white-reference list"""

    bl_idname = "urushi.hdr_clear_files"
    bl_label = "Clear RAW Files"

    role: bpy.props.EnumProperty(name="Role", items=_ROLE_ITEMS, default='BRACKET')

    def run(self, context: bpy.types.Context) -> None:
        _collection(context.scene.urushi.hdr, self.role).clear()


def _load_image(path: Path) -> bpy.types.Image:
    """Load (or reload) the EXR as a float image; raw camera RGB is data, not a colour space."""
    image = bpy.data.images.load(str(path), check_existing=True)
    image.reload()
    image.colorspace_settings.name = 'Non-Color'
    return image


class URUSHI_OT_merge_hdr(JobOperator, bpy.types.Operator):
    """Merge the bracket of RAW photos into a linear HDR EXR (divided by the white reference, if any) and load it as an image (Esc cancels)"""

    bl_idname = "urushi.merge_hdr"
    bl_label = "Merge HDR Bracket"
    handled = JobOperator.handled + (ValueError,)

    def prepare(self, context: bpy.types.Context) -> jobs.Work:
        from ..core import hdr
        from ..core.util.errors import UrushiInputError

        props = context.scene.urushi.hdr
        paths = [bpy.path.abspath(item.filepath) for item in props.frames]
        white = [bpy.path.abspath(item.filepath) for item in props.white_frames]
        overrides = {p: item.exposure_override_s for p, item in zip(paths, props.frames) if item.exposure_override_s > 0}
        overrides.update({p: item.exposure_override_s for p, item in zip(white, props.white_frames)
                          if item.exposure_override_s > 0})
        if not paths:
            raise UrushiInputError("No bracket: add the RAW frames first (Add Bracket Files)")
        out = Path(bpy.path.abspath(props.output_path)) if props.output_path else \
            Path(paths[0]).with_name(Path(paths[0]).stem + "_hdr.exr")
        staged = self.staging.file(out)
        self.staging.file(hdr.variance_path(out))  # written beside it by image.write
        options = dict(white=white or None, clip_fraction=props.clip_fraction, estimator=props.estimator,
                       exposures=overrides, use_estimated_ratios=props.use_estimated_ratios,
                       white_region=props.white_region if white else None)

        def work(progress: ProgressCallback, on_main: jobs.OnMain) -> tuple:
            warnings: list[str] = []  # no bpy in here: the worker reads only the values copied above
            image = hdr.merge(paths, progress=progress, warn=warnings.append, **options)
            image.write(staged)  # moved onto ``out`` with its variance file once the job succeeded
            return image.meta, out, warnings

        return work

    def apply(self, context: bpy.types.Context, result) -> None:
        meta, out, warnings = result
        props = context.scene.urushi.hdr
        by_name = {f["file"]: f for f in meta["frames"]}
        for item in props.frames:
            frame = by_name.get(Path(item.filepath).name)
            if frame is not None:
                item.exposure_s = frame["exposure_s"]
                item.saturated_percent = 100.0 * frame["saturated_fraction"]
        white_meta = meta.get("white") or {}
        white_times = dict(zip(white_meta.get("files", []), white_meta.get("exposure_times_s", [])))
        for item in props.white_frames:
            item.exposure_s = white_times.get(Path(item.filepath).name, 0.0)
        props.has_result = True
        props.image = _load_image(out)
        props.result_path = str(out)
        props.clipped_percent = 100.0 * meta["clipped_fraction"]
        props.clipped_pixels = meta["clipped_pixels"]
        props.has_white = bool(white_meta)
        props.white_factor = white_meta.get("factor", (0.0, 0.0, 0.0))
        props.unit = meta["unit"]
        props.meta_json = json.dumps(meta)
        self.warn(warnings)
        self.report({'INFO'}, f"Merged {len(meta['files'])} frames into {out.name}: "
                              f"{props.clipped_percent:.3g} % clipped in every frame")
