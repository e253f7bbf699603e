"""Operator "Measure Roughness": R of a laser scan (paper §3), previews, library."""

from __future__ import annotations

import json
from pathlib import Path

import bpy

from ..addon import file_types, images, jobs
from ..core.util.errors import UrushiError
from ..core.util.progress import ProgressCallback
from ._job import JobOperator

#: Preview field of scene.urushi.roughness → image name; the keys follow core.heightmap.plots.plot_all.
_PREVIEWS = {f"preview_{key}": f"Urushi R {key}" for key in ("deviation", "normals", "shaded")}


def _anisotropy(res) -> dict:
    """Anisotropic R and the tie range, stored with R's settings in the sample library (issue 19)."""
    keys = ("R_u", "R_v", "anisotropy_angle_deg", "anisotropy", "anisotropy_stderr", "isotropic", "R_tie_range",
            "R_tie_choice")
    return {key: getattr(res, key) for key in keys}


class URUSHI_OT_measure_roughness(JobOperator, bpy.types.Operator):
    """Compute the roughness R (standard deviation of surface normals) of a laser height map (Esc cancels)"""

    bl_idname = "urushi.measure_roughness"
    bl_label = "Measure Roughness"

    filepath: bpy.props.StringProperty(subtype='FILE_PATH', options={'SKIP_SAVE'})
    filter_glob: bpy.props.StringProperty(default=file_types.glob(file_types.HEIGHT_MAP), options={'HIDDEN'})

    def invoke(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        if self.filepath:  # dropped on the viewport (panels/menus.URUSHI_FH_height_map)
            return self.execute(context)
        self.filepath = context.scene.urushi.roughness.filepath
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}

    def prepare(self, context: bpy.types.Context) -> jobs.Work:
        from ..core import heightmap
        from ..addon.roughness_props import unit_fields
        from ..core.heightmap import plots

        props = context.scene.urushi.roughness
        path = Path(bpy.path.abspath(self.filepath or props.filepath))
        props.filepath = str(path)
        # The panel's unit fields apply only where the format has none (the panel shows just those).
        fields = unit_fields(str(path))
        load = dict(height_unit=props.height_unit if "height_unit" in fields else None,
                    pitch=(props.pitch_x_um, props.pitch_y_um) if "pitch_x_um" in fields else None,
                    pitch_unit="um", xy_unit=props.xy_unit if "xy_unit" in fields else None)
        options = dict(crop=(props.crop_x, props.crop_y, props.crop_w, props.crop_h) if props.use_crop else None,
                       region=(props.region_x, props.region_y, props.region_w, props.region_h)
                       if props.use_region else None,
                       detrend=props.detrend_spec(), border=props.border, normals=props.normals, k=props.k)
        self._path = path

        def work(progress: ProgressCallback, on_main: jobs.OnMain) -> tuple:
            # No bpy in here: the worker thread reads only the values copied above.
            res = heightmap.roughness(heightmap.load(path, **load), progress=progress, **options)
            drawn = images.draw_plots(lambda folder: {f"preview_{k}": p for k, p in plots.plot_all(res, folder).items()})
            return res, drawn

        return work

    def apply(self, context: bpy.types.Context, result) -> None:
        from ..core.util.results import to_jsonable

        res, drawn = result
        props = context.scene.urushi.roughness
        plot_error = images.show_plots(props, _PREVIEWS, drawn)
        props.has_result = True
        props.R, props.Sdq, props.asin_R_deg, props.n_valid = res.R, res.Sdq, res.asin_R_deg, res.n_valid
        props.Sq_nm = res.Sq_m * 1e9
        props.R_u, props.R_v, props.anisotropy_angle_deg = res.R_u, res.R_v, res.anisotropy_angle_deg
        props.R_tie_low, props.R_tie_high = res.R_tie_range or (res.R, res.R)
        props.R_tie_choice = res.R_tie_choice or ""
        props.R_noise_floor = res.R_noise_floor or 0.0
        props.R_noise_corrected = res.R_noise_corrected or 0.0
        props.noise_sigma_nm = (res.noise_sigma_m or 0.0) * 1e9
        settings = to_jsonable(res.settings)
        props.settings_json = json.dumps(settings)
        props.warnings = " | ".join(res.warnings)
        self.warn(res.warnings)
        if plot_error is not None:  # R is the result; the previews are optional (no matplotlib)
            self.report({'WARNING'}, f"R measured, previews not drawn: {plot_error}")
        self._store_in_library(context, self._path, res.R, {**settings, **_anisotropy(res)})
        self.report({'INFO'}, f"R = {res.R:.5g} (asin R = {res.asin_R_deg:.3g}°, Sdq = {res.Sdq:.4g}, "
                              f"{res.n_valid} normals, {props.normals})")

    def _store_in_library(self, context: bpy.types.Context, path: Path, R: float, settings: dict) -> None:
        from ..addon import library
        from ..core.calibration.library import sha256_file

        props = context.scene.urushi.roughness
        name = props.sample_name or path.stem
        try:
            library.add_or_update_sample(context.scene, name, R=R, R_settings=settings,
                                         R_input_sha256=sha256_file(path), source="measured")
        except UrushiError as exc:
            self.report({'WARNING'}, f"R not stored in the sample library: {exc}")
            return
        props.sample_name = name
