"""Operator "Fit Beckmann Roughness": m of a flat sample from its HDR image (paper §4.2)."""

from __future__ import annotations

import json
from pathlib import Path

import bpy

from ..addon import images, jobs
from ..core.util.errors import UrushiError, UrushiInputError
from ..core.util.progress import ProgressCallback
from ._job import JobOperator


class URUSHI_OT_fit_flat(JobOperator, bpy.types.Operator):
    """Fit the Beckmann roughness m (eq. 10) to the highlight of a flat sample's HDR image (Esc cancels)"""

    bl_idname = "urushi.fit_flat"
    bl_label = "Fit Beckmann Roughness"

    filepath: bpy.props.StringProperty(subtype='FILE_PATH', options={'HIDDEN', 'SKIP_SAVE'},
                                       description="HDR EXR to fit (a dropped file); empty: the panel's source")

    def prepare(self, context: bpy.types.Context) -> jobs.Work:
        from ..core import fit
        from ..core.fit import plots

        props = context.scene.urushi.fit_flat
        if self.filepath:  # dropped on the viewport (panels/menus.URUSHI_FH_hdr_image) or from a script
            props.source, props.filepath = 'FILE', self.filepath
        if props.source == 'IMAGE':
            if props.image is None:
                raise UrushiInputError("no Image chosen; pick the HDR image datablock")
            data, name, path = images.image_to_array(props.image), props.image.name, None
        else:
            path = Path(bpy.path.abspath(props.filepath))
            if not path.is_file():
                raise UrushiInputError(f"{path}: no such file; choose the HDR EXR of the flat sample")
            data, name = path, path.stem
        options = dict(distance_m=props.distance, light_radius_m=props.light_radius,
                       light_model=props.light_model, footprint=props.footprint, model=props.model,
                       amplitude=props.amplitude, offset=props.offset, method=props.method, channel=props.channel)
        deg_per_px = props.deg_per_px
        self._name, self._path = name, path

        def work(progress: ProgressCallback, on_main: jobs.OnMain) -> tuple:
            # No bpy in here: the worker thread reads only the values copied above.
            res = fit.fit_flat(data, deg_per_px, progress=progress, **options)
            drawn = images.draw_plots(lambda folder: {"plot_image": plots.plot_profile(res, folder / "fit_flat.png")})
            return res, drawn

        return work

    def apply(self, context: bpy.types.Context, result) -> None:
        res, drawn = result
        props = context.scene.urushi.fit_flat
        props.has_result = True
        props.m, props.m_stderr, props.rmse = res.m, res.m_stderr, res.rmse
        props.grid_i, props.E_min = res.grid.grid_i or 0, res.grid.E_min or 0.0
        props.hwhm_px, props.implied_f0 = res.region.hwhm_px, res.linear.implied_f0 or 0.0
        props.result_model = res.model
        props.warnings = " | ".join(res.warnings)
        props.result_json = json.dumps(res.to_dict())
        self.warn(res.warnings)
        error = images.show_plots(props, {"plot_image": "Urushi flat fit"}, drawn)
        if error is not None:
            self.report({'WARNING'}, f"no plot: {error}")
        if res.model == "beckmann":
            self._store_in_library(context, self._name, self._path, res)
        self.report({'INFO'}, f"m = {res.m:.6g} ± {res.m_stderr:.2g} ({res.model}), RMSE {res.rmse:.4g}")

    def _store_in_library(self, context, name: str, path, res) -> None:
        from ..addon import library
        from ..core.calibration.library import sha256_file

        props = context.scene.urushi.fit_flat
        sample = props.sample_name or name
        settings = {k: v for k, v in res.to_dict().items()
                    if k in ("model", "amplitude_mode", "method", "deg_per_px", "distance_m", "light_radius_m",
                             "light_model", "footprint", "channel", "grid_i", "rmse")}
        try:
            library.add_or_update_sample(context.scene, sample, m=res.m, m_stderr=res.m_stderr, m_settings=settings,
                                         m_input_sha256=sha256_file(path) if path is not None else None,
                                         source="measured")
        except UrushiError as exc:
            self.report({'WARNING'}, f"m not stored in the sample library: {exc}")
            return
        props.sample_name = sample
