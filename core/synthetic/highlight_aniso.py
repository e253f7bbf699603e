"""Synthetic HDR images of an anisotropic Beckmann highlight (the truth of ``fit-flat --anisotropic``).

The same forward model as :func:`urushi.core.synthetic.highlight.flat_highlight` (exact
half-vectors, pixel footprint and light area with rules of twice the fit's order,
``boost = 2``), with the lobe of :mod:`urushi.core.optics.anisotropic`. The truth travels in
``meta["truth"]``.
"""

from __future__ import annotations

import math

import numpy as np

from ..fit import model as fm
from ..fit.flat_aniso import AnisotropicLobe
from ..hdr import HDRImage

#: Pixels per chunk × quadrature points: bounds the generator's memory.
_CHUNK = 1_000_000


def flat_highlight_anisotropic(m_u: float, m_v: float, angle_deg: float, *, width: int = 192, height: int = 192,
                               deg_per_px: float = 0.1, distance_m: float = 1.16, light_radius_m: float = 0.0,
                               light_shape: str = "disk", footprint: bool = True, amplitude: float = 1.0,
                               offset: float = 0.0, noise_rel: float = 0.0, seed: int = 0,
                               boost: float = 2.0) -> HDRImage:
    """An HDR image of a flat sample with an anisotropic Beckmann lobe, level (normal +z).

    Parameters
    ----------
    m_u, m_v
        RMS slopes along u and v.
    angle_deg
        Angle of u from world +x (image right) towards +y (image up), degrees.
    width, height, deg_per_px, distance_m
        The camera (pixels, degrees per pixel at the centre, metres).
    light_radius_m, light_shape
        The co-located light's radius (m) and shape.
    footprint
        Integrate over each pixel's area.
    amplitude, offset
        ``I = amplitude · f + offset`` with ``f`` the stretched eq. 10 (peak ``1/(m_u m_v)``).
    noise_rel, seed
        Gaussian noise of standard deviation ``noise_rel · peak`` (its variance is returned).
    boost
        Quadrature order relative to the fit's (:func:`urushi.core.fit.model.quadrature_orders`).

    Examples
    --------
    >>> img = flat_highlight_anisotropic(0.03, 0.015, 30.0, width=64, height=64)
    >>> img.rgb.shape, img.meta["truth"]["angle_deg"]
    ((64, 64, 3), 30.0)
    """
    capture = fm.FlatGeometry(width, height, deg_per_px, distance_m, light_radius_m, light_shape)
    sigma_px = min(m_u, m_v) / math.sqrt(2.0) / capture.rad_per_px
    quad = fm.quadrature_orders(sigma_px, capture.light_blur_px(), footprint, light_radius_m > 0, boost)
    ys, xs = np.mgrid[0:height, 0:width]
    xs, ys = xs.ravel().astype(np.float64), ys.ravel().astype(np.float64)
    f = np.empty(xs.size)
    step = max(1, _CHUNK // (quad.footprint ** 2 * quad.light_rings * quad.light_angles))
    for a in range(0, xs.size, step):
        tables = fm.build_tables(capture, xs[a:a + step], ys[a:a + step], (0.0, 0.0, 1.0), quad, slopes=True)
        f[a:a + step] = AnisotropicLobe(tables).average(m_u, m_v, math.radians(angle_deg))[0]
    intensity = (amplitude * f + offset).reshape(height, width)
    sd = noise_rel * float(intensity.max())
    rng = np.random.default_rng(seed)
    noisy = intensity + rng.standard_normal(intensity.shape) * sd if sd > 0 else intensity
    rgb = np.repeat(noisy[..., None], 3, axis=2).astype(np.float32)
    var = np.full_like(rgb, sd * sd if sd > 0 else np.nan)
    truth = {"m_u": m_u, "m_v": m_v, "angle_deg": angle_deg, "amplitude": amplitude, "offset": offset,
             "deg_per_px": deg_per_px, "distance_m": distance_m, "light_radius_m": light_radius_m,
             "light_shape": light_shape, "footprint": footprint, "noise_rel": noise_rel, "seed": seed,
             "quadrature": [quad.footprint, quad.light_rings, quad.light_angles]}
    return HDRImage(rgb=rgb, valid=np.ones((height, width), dtype=bool), variance=var,
                    meta={"synthetic": True, "software": "urushi synthetic flat_highlight_anisotropic", "truth": truth})
