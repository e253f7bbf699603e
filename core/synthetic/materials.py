"""The analytic image of the flat capture for a material of eq. 14 (known truth for renders).

Co-located camera and point light at (0, 0, d) over the plane z = 0 (docs/design.md, Fig. 9),
radiant intensity I (W/sr). A pixel sees the point p with the unit direction l̂ = v̂ towards
the lamp, irradiance E = I (n·l̂) / |p − lamp|², and radiance

    L = (ρ_d / π + f_s(l̂, v̂)) · E,

with ρ_d the diffuse colour and f_s the Cook–Torrance specular BRDF of
:func:`urushi.core.optics.microfacet.cook_torrance_specular` (Beckmann or GGX, Smith G2, exact
dielectric Fresnel; eq. 14 with c = 1/(4π)). The pixel value is the mean of L over the
pixel's footprint (Cycles' 1-pixel box filter), estimated on an s × s grid of sub-pixel
positions.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..capture import geometry
from ..optics.microfacet import cook_torrance_specular


def flat_capture_image(alpha: float, *, ior: float = 1.5, base_color: Sequence[float] = (0.0, 0.0, 0.0),
                       width: int = 96, height: int = 96, deg_per_px: float = 0.0246,
                       distance_m: float = 1.16, intensity_w_sr: float = 1.0,
                       distribution: str = "beckmann", supersample: int = 4) -> np.ndarray:
    """Radiance image (height, width, 3) in W/(m² sr) of the flat capture, row 0 = top.

    Parameters
    ----------
    alpha
        Roughness of the distribution: Beckmann m, or GGX α.
    ior
        Relative refractive index for the dielectric Fresnel term.
    base_color
        Diffuse reflectance ρ_d per channel (linear RGB).
    width, height, deg_per_px, distance_m
        The capture (docs/design.md geometry convention).
    intensity_w_sr
        Radiant intensity of the point light, W/sr.
    distribution
        ``"beckmann"`` or ``"ggx"``.
    supersample
        Sub-pixel samples per axis for the box-filtered pixel.
    """
    offsets = (np.arange(supersample) + 0.5) / supersample - 0.5
    y, x = np.mgrid[0:height, 0:width].astype(np.float64)
    lamp = geometry.camera_position(distance_m)
    normal = np.array([0.0, 0.0, 1.0])
    rho = np.asarray(base_color, dtype=np.float64) / np.pi
    total = np.zeros((height, width, 3))
    for dy in offsets:
        for dx in offsets:
            p = geometry.flat_points(width, height, deg_per_px, distance_m, x + dx, y + dy)
            to_lamp = lamp - p
            r2 = np.sum(to_lamp * to_lamp, axis=-1)
            l_hat = to_lamp / np.sqrt(r2)[..., None]
            f_s = cook_torrance_specular(normal, l_hat, l_hat, alpha, ior, distribution=distribution)
            irradiance = intensity_w_sr * l_hat[..., 2] / r2
            total += (rho + f_s[..., None]) * irradiance[..., None]
    return total / supersample ** 2
