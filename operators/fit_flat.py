"""Operator "Fit Beckmann Roughness": m of a flat sample from its HDR image (paper §4.2)."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import bpy
import numpy as np

from ..core.util.errors import UrushiError, UrushiInputError


def image_rgba(image: bpy.types.Image) -> np.ndarray:
    """(H, W, 4) float32 pixels of an Image datablock, row 0 at the top (EXR convention)."""
    w, h = image.size
    if w == 0 or h == 0:
        raise UrushiInputError(f"image {image.name!r} has no pixels; load or reload it")
    buf = np.empty(w * h * image.channels, dtype=np.float32)
    image.pixels.foreach_get(buf)
    px = buf.reshape(h, w, image.channels)[::-1]  # Blender stores the bottom row first
    if image.channels == 4:
        return np.ascontiguousarray(px)
    rgb = px[..., :3] if image.channels >= 3 else np.repeat(px[..., :1], 3, axis=-1)
    return np.concatenate([rgb, np.ones((h, w, 1), np.float32)], axis=-1)


class URUSHI_OT_fit_flat(bpy.types.Operator):
    """Fit the Beckmann roughness m (eq. 10) to the highlight of a flat sample's HDR image"""

    bl_idname = "urushi.fit_flat"
    bl_label = "Fit Beckmann Roughness"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context: bpy.types.Context) -> set[str]:
        from ..core import fit
        from ..core.fit import plots

        props = context.scene.urushi.fit_flat
        try:
            if props.source == 'IMAGE':
                if props.image is None:
                    raise UrushiInputError("no Image chosen; pick the HDR image datablock")
                data, name, path = image_rgba(props.image), props.image.name, None
            else:
                path = Path(bpy.path.abspath(props.filepath))
                if not path.is_file():
                    raise UrushiInputError(f"{path}: no such file; choose the HDR EXR of the flat sample")
                data, name = path, path.stem
            res = fit.fit_flat(data, props.deg_per_px, distance_m=props.distance_mm / 1000.0,
                               light_radius_m=props.light_radius_mm / 1000.0, light_model=props.light_model,
                               footprint=props.footprint, model=props.model, amplitude=props.amplitude,
                               offset=props.offset, method=props.method, channel=props.channel)
        except (UrushiError, OSError) as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        props.has_result = True
        props.m, props.m_stderr, props.rmse = res.m, res.m_stderr, res.rmse
        props.grid_i, props.E_min = res.grid.grid_i or 0, res.grid.E_min or 0.0
        props.hwhm_px, props.implied_f0 = res.region.hwhm_px, res.linear.implied_f0 or 0.0
        props.result_model = res.model
        props.warnings = " | ".join(res.warnings)
        props.result_json = json.dumps(res.to_dict())
        for line in res.warnings:
            self.report({'WARNING'}, line)
        self._plot(props, res, plots)
        if res.model == "beckmann":
            self._store_in_library(context, name, path, res)
        self.report({'INFO'}, f"m = {res.m:.6g} ± {res.m_stderr:.2g} ({res.model}), RMSE {res.rmse:.4g}")
        return {'FINISHED'}

    def _plot(self, props, res, plots) -> None:
        try:
            folder = Path(tempfile.mkdtemp(prefix="urushi_fit_flat_"))
            path = plots.plot_profile(res, folder / "fit_flat_profile.png")
        except (UrushiError, OSError) as exc:  # no matplotlib inside this Blender: the fit still stands
            self.report({'WARNING'}, f"no plot: {exc}")
            return
        old = props.plot_image
        props.plot_image = None
        if old is not None and old.users == 0:
            bpy.data.images.remove(old)
        image = bpy.data.images.load(str(path), check_existing=False)
        image.name = "Urushi flat fit"
        image.pack()
        props.plot_image = image
        props.plot_path = str(path)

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
