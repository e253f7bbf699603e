"""Synthetic HDR images of a flat glossy sample under the paper's capture (Fig. 9).

Rendered from the exact forward model of :mod:`core.fit.model` with every option on: the
half-vector of each (pixel point, light point) pair from the full geometry, the pixel's
area and the light's area integrated with rules of twice the order the fit uses
(``boost = 2``), optional off-axis light, tilted sample, offset, noise and clipping.
The truth travels in ``meta["truth"]``.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence, Tuple

import numpy as np

from ..fit import model as fm
from ..hdr import HDRImage

#: Pixels per chunk × quadrature points: bounds the generator's memory (~100 MB).
_CHUNK = 1_500_000


def flat_highlight(m: float, *, width: int = 512, height: int = 512, deg_per_px: float = 0.0246,
                   distance_m: float = 1.16, light_radius_m: float = 0.0, light_shape: str = "disk",
                   light_position_m: Optional[Sequence[float]] = None, footprint: bool = True,
                   model: str = "beckmann", amplitude: float = 1.0, offset: float = 0.0,
                   physical: bool = False, ior: float = 1.5, white_reflectance: float = 1.0,
                   normal: Tuple[float, float, float] = (0.0, 0.0, 1.0), noise_rel: float = 0.0,
                   noise_gain: float = 0.0, clip: Optional[float] = None, color: Tuple[float, float, float] = (1.0, 1.0, 1.0),
                   seed: int = 0, boost: float = 2.0) -> HDRImage:
    """An HDR image of the highlight of a flat sample of roughness ``m``.

    Parameters
    ----------
    m
        Roughness (the lobe's parameter: Beckmann/GGX m).
    width, height, deg_per_px, distance_m
        The camera: pixels, angle of the central pixel (degrees), distance (m).
    light_radius_m, light_shape, light_position_m
        The light: radius (m), ``"disk"``/``"sphere"``, centre (default at the camera).
    footprint
        Integrate over each pixel's area.
    model
        Lobe (``beckmann``, ``ggx``, ``phong``, ``gaussian``).
    amplitude, offset
        ``I = amplitude · f + offset``; with ``physical`` the amplitude is F0 and ``f``
        includes Fresnel, shadowing and ``1/(4 cos θ_l cos θ_v ρ_white)``.
    normal
        Sample normal (tilt moves the peak off centre).
    noise_rel, noise_gain
        Gaussian noise of variance ``(noise_rel · peak)² + noise_gain · I`` per channel
        (times the channel's colour²), independent between channels (read noise relative
        to the peak, and shot-noise-like); the variance is returned.
    clip
        Pixels whose true value exceeds ``clip`` are set to it and marked invalid (A = 0),
        like an HDR merge.
    color
        RGB multipliers of the intensity (Rec. 709 luminance of (1, 1, 1) is 1).
    seed
        Noise seed.
    boost
        Quadrature order relative to the fit's (see :func:`core.fit.model.quadrature_orders`).

    Returns
    -------
    HDRImage
        float32 ``rgb``, ``valid``, ``variance`` and ``meta["truth"]`` (all the inputs).
    """
    capture = fm.FlatGeometry(width, height, deg_per_px, distance_m, light_radius_m, light_shape,
                         tuple(light_position_m) if light_position_m is not None else None)
    sigma_px = m / math.sqrt(2.0) / capture.rad_per_px
    quad = fm.quadrature_orders(sigma_px, capture.light_blur_px(), footprint, light_radius_m > 0, boost)
    p = float(fm.width_to_param(model, m))
    ys, xs = np.mgrid[0:height, 0:width]
    xs, ys = xs.ravel().astype(np.float64), ys.ravel().astype(np.float64)
    # Pixels far out in the tail: the lobe is below 1e-15 of its peak even at the nearest
    # point the blurs can reach, so they are left exactly at the offset.
    nrm = np.asarray(normal, dtype=np.float64)
    point = fm.FlatGeometry(width, height, deg_per_px, distance_m, light_position_m=capture.light_position_m)
    reach = capture.light_blur_px() + 1.0
    t_center = fm.build_tables(point, xs, ys, nrm, fm.Quadrature()).tan2_h[:, 0]
    phi_px = np.arctan(np.sqrt(t_center)) / capture.rad_per_px
    phi_near = np.maximum(phi_px - reach, 0.0) * capture.rad_per_px
    peak_log = float(np.log(fm.lobe(model, np.zeros(1), p)[0][0]))
    near_log = np.log(np.maximum(fm.lobe(model, np.tan(phi_near) ** 2, p)[0], 1e-300))
    active = np.nonzero(near_log - peak_log > -35.0)[0]
    f = np.zeros(xs.size)
    step = max(1, _CHUNK // (quad.footprint ** 2 * quad.light_rings * quad.light_angles * 1))
    for a in range(0, active.size, step):
        idx = active[a:a + step]
        tables = fm.build_tables(capture, xs[idx], ys[idx], nrm, quad, physical, ior)
        f[idx] = fm.evaluate(model, tables, p, physical, white_reflectance)[0]
    intensity = amplitude * f + offset
    peak_value = float(intensity.max())
    variance = (noise_rel * peak_value) ** 2 + noise_gain * np.maximum(intensity, 0.0)
    col = np.asarray(color, dtype=np.float64)
    clean = intensity.reshape(height, width)[..., None] * col
    var = variance.reshape(height, width)[..., None] * col * col
    rng = np.random.default_rng(seed)
    # Independent noise per channel, as a camera's colour channels have.
    rgb = clean + rng.standard_normal(clean.shape) * np.sqrt(var) if np.any(variance > 0) else clean
    valid = np.ones((height, width), dtype=bool)
    if clip is not None:
        # As in an HDR merge: a pixel is lost when its true value saturates, and what is
        # recorded is the clip level (a lower bound).
        valid = intensity.reshape(height, width) <= clip
        rgb = np.where(valid[..., None], rgb, clip * col)
    rgb = rgb.astype(np.float32)
    var = var.astype(np.float32) if np.any(variance > 0) else np.full_like(rgb, np.nan)
    truth = {"m": m, "model": model, "amplitude": amplitude, "offset": offset, "physical": physical, "ior": ior,
             "deg_per_px": deg_per_px, "distance_m": distance_m, "light_radius_m": light_radius_m,
             "light_shape": light_shape, "light_position_m": None if light_position_m is None else list(light_position_m),
             "footprint": footprint, "normal": list(map(float, nrm)), "noise_rel": noise_rel, "noise_gain": noise_gain,
             "clip": clip, "seed": seed, "quadrature": [quad.footprint, quad.light_rings, quad.light_angles]}
    return HDRImage(rgb=rgb, valid=valid, variance=var,
                    meta={"synthetic": True, "software": "urushi synthetic flat_highlight", "truth": truth})
