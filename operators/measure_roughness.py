"""Operator "Measure Roughness": R of a laser scan (paper §3), previews, library."""

from __future__ import annotations

import hashlib
import json
import shutil
import tempfile
from pathlib import Path

import bpy

from ..core.heightmap import formats
from ..core.util.errors import UrushiError

_PREVIEWS = ("deviation", "normals", "shaded")


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _load_previews(props, files: dict[str, Path] | None) -> None:
    """Replace the preview images with the new PNGs, packed into the .blend (None: no previews,
    so that previews of an earlier height map are not shown next to this R)."""
    for key in _PREVIEWS:
        old = getattr(props, f"preview_{key}")
        setattr(props, f"preview_{key}", None)
        if old is not None and old.users == 0:
            bpy.data.images.remove(old)
        if files is None:
            continue
        image = bpy.data.images.load(str(files[key]), check_existing=False)
        image.name = f"Urushi R {key}"
        image.pack()
        setattr(props, f"preview_{key}", image)


class URUSHI_OT_measure_roughness(bpy.types.Operator):
    """Compute the roughness R (standard deviation of surface normals) of a laser height map"""

    bl_idname = "urushi.measure_roughness"
    bl_label = "Measure Roughness"
    bl_options = {'REGISTER', 'UNDO'}

    filepath: bpy.props.StringProperty(subtype='FILE_PATH', options={'SKIP_SAVE'})
    filter_glob: bpy.props.StringProperty(default=formats.FILTER_GLOB, options={'HIDDEN'})

    def invoke(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        self.filepath = context.scene.urushi.roughness.filepath
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}

    def execute(self, context: bpy.types.Context) -> set[str]:
        from ..core import heightmap
        from ..core.heightmap import plots
        from ..core.util.results import to_jsonable

        props = context.scene.urushi.roughness
        path = Path(bpy.path.abspath(self.filepath or props.filepath))
        props.filepath = str(path)
        folder = Path(tempfile.mkdtemp(prefix="urushi_roughness_"))
        try:
            units = formats.for_path(path).units  # the panel's unit fields apply only where the file has none
            hm = heightmap.load(path, height_unit=None if units == formats.UNITS_FROM_FILE else props.height_unit,
                                pitch=(props.pitch_x_um, props.pitch_y_um) if units == formats.UNITS_GIVEN else None,
                                pitch_unit="um", xy_unit=props.xy_unit if units == formats.UNITS_XYZ else None)
            crop = (props.crop_x, props.crop_y, props.crop_w, props.crop_h) if props.use_crop else None
            res = heightmap.roughness(hm, crop=crop, detrend=props.detrend_spec(), border=props.border,
                                      normals=props.normals, k=props.k)
            try:
                files = plots.plot_all(res, folder)
            except ImportError as exc:  # R is the result; the previews are optional (no matplotlib)
                files, plot_error = None, f"R measured, previews not drawn: {exc}"
            else:
                plot_error = None
            _load_previews(props, files)
        except (UrushiError, OSError) as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        finally:
            shutil.rmtree(folder, ignore_errors=True)
        props.has_result = True
        props.R, props.Sdq, props.asin_R_deg, props.n_valid = res.R, res.Sdq, res.asin_R_deg, res.n_valid
        props.Sq_nm = res.Sq_m * 1e9
        props.R_noise_floor = res.R_noise_floor or 0.0
        props.R_noise_corrected = res.R_noise_corrected or 0.0
        props.noise_sigma_nm = (res.noise_sigma_m or 0.0) * 1e9
        settings = to_jsonable(res.settings)
        props.settings_json = json.dumps(settings)
        props.warnings = " | ".join(res.warnings)
        for line in [*res.warnings, *([plot_error] if plot_error else [])]:
            self.report({'WARNING'}, line)
        self._store_in_library(context, path, res.R, settings)
        self.report({'INFO'}, f"R = {res.R:.5g} (asin R = {res.asin_R_deg:.3g}°, Sdq = {res.Sdq:.4g}, "
                              f"{res.n_valid} normals, {props.normals})")
        return {'FINISHED'}

    def _store_in_library(self, context: bpy.types.Context, path: Path, R: float, settings: dict) -> None:
        from ..addon import library

        props = context.scene.urushi.roughness
        name = props.sample_name or path.stem
        try:
            library.add_or_update_sample(context.scene, name, R=R, R_settings=settings,
                                         R_input_sha256=_sha256(path), source="measured")
        except UrushiError as exc:
            self.report({'WARNING'}, f"R not stored in the sample library: {exc}")
            return
        props.sample_name = name
