"""Brute-force reference renderer of the flat capture, written only for tests.

It shares no code with ``core/fit`` or ``core/capture``: its own pinhole camera, its own
Beckmann, GGX, Fresnel and Smith functions written from their equations, and plain dense
integration instead of the fit's Gauss rules and tables. Tests compare ``fit.fit_flat``
against images from here, so that the fit's accuracy is checked against *different* code
(issue 23); agreement with the fit's own generator (``core/synthetic``) would only be
self-consistency.

What a pixel records (paper §4.2, Fig. 9; camera straight above a level sample at distance
d, light a uniform disc of radius r at the camera, facing the sample):

    I(x, y) = A · (1/|pixel|) ∬_pixel (1/Ω) ∫_disc f(tan²φ_h(p, l)) dω_l dp

* the pixel's area: an S × S grid of sub-pixel midpoints (the midpoint rule misses a
  fraction 1/S² of the box's variance 1/12 px², so the footprint's effect on m is exact to
  about 1/S² of itself);
* the light: midpoint rule over equal-area rings × equally spaced angles over the disc,
  each point weighted by its solid angle seen from the surface point (cos θ_e dA / dist²);
* f: the paper's eq. 10 (Beckmann) or eq. 11 (GGX); ``physical=True`` multiplies by
  F(l·h) · G2 / (4 cos θ_l cos θ_v ρ_white): the image of a dielectric of index ``ior``
  normalized by a white Lambertian reference of reflectance ρ_white (then A = 1).

Convergence, measured at m = 0.0015 under the 4 mm disc (the hardest case, blur wider than
the lobe): the fitted m moves by 0.05 % from 8 to 16 rings and by < 0.003 % from 16 to 24;
by 0.008 % from 8 to 16 sub-pixels per axis; 8 or 16 angles agree to 1e-9.

Pixel coordinates: x = column, y = row from the top, centres at integers, principal
point ((W−1)/2, (H−1)/2), f_px = 1/tan(deg_per_px) (docs/design.md).
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np
from scipy.special import erf

#: Sub-pixel × light samples per chunk (bounds memory to ~0.5 GB of float64 temporaries).
_CHUNK = 2_000_000


def beckmann_eq10(tan2: np.ndarray, m: float) -> np.ndarray:
    """Paper eq. 10: exp(−tan²φ/m²) / (m² cos⁴φ), with 1/cos⁴ = (1 + tan²)²."""
    return np.exp(-tan2 / (m * m)) * (1.0 + tan2) ** 2 / (m * m)


def ggx_eq11(tan2: np.ndarray, m: float) -> np.ndarray:
    """Paper eq. 11: m² / (cos⁴φ (m² + tan²φ)²)."""
    return m * m * (1.0 + tan2) ** 2 / (m * m + tan2) ** 2


LOBES = {"beckmann": beckmann_eq10, "ggx": ggx_eq11}


def beckmann_anisotropic(sx: np.ndarray, sy: np.ndarray, m_u: float, m_v: float, angle_rad: float) -> np.ndarray:
    """Eq. 10 stretched along u = (cos a, sin a), v = (−sin a, cos a) for slopes s = (h_x/h_z, h_y/h_z):
    exp(−(s·u)²/m_u² − (s·v)²/m_v²) / (m_u m_v cos⁴φ), 1/cos⁴ = (1 + |s|²)²."""
    along_u = sx * math.cos(angle_rad) + sy * math.sin(angle_rad)
    along_v = sy * math.cos(angle_rad) - sx * math.sin(angle_rad)
    return np.exp(-(along_u / m_u) ** 2 - (along_v / m_v) ** 2) * (1.0 + sx * sx + sy * sy) ** 2 / (m_u * m_v)


def fresnel_unpolarized(c: np.ndarray, ior: float) -> np.ndarray:
    """Exact Fresnel reflectance of a dielectric for unpolarized light, c = cos(l, h).

    Cook & Torrance (1982): g = √(n² − 1 + c²),
    F = ½ (g − c)²/(g + c)² · [1 + (c(g + c) − 1)² / (c(g − c) + 1)²].
    """
    g = np.sqrt(ior * ior - 1.0 + c * c)
    return 0.5 * ((g - c) / (g + c)) ** 2 * (1.0 + ((c * (g + c) - 1.0) / (c * (g - c) + 1.0)) ** 2)


def smith_lambda_beckmann(tan2: np.ndarray, m: float) -> np.ndarray:
    """Smith Λ for the Beckmann NDF (Walter et al. 2007): a = 1/(m tan θ),
    Λ = (erf(a) − 1)/2 + exp(−a²)/(2 a √π); 0 at normal incidence."""
    with np.errstate(divide="ignore"):
        a = 1.0 / (m * np.sqrt(tan2))
    lam = 0.5 * (erf(a) - 1.0) + np.exp(-a * a) / (2.0 * a * math.sqrt(math.pi))
    return np.where(np.isfinite(a), lam, 0.0)


def _disc(radius_m: float, rings: int, angles: int):
    """Midpoint points (a, b) on a disc of ``radius_m`` and their area weights.

    Rings at the midpoints of equal-area annuli (ρ² uniform), so every point carries the
    same area; the blur's variance (linear in ρ²) is then integrated exactly and the next
    moment to 1/(4 N²) of itself.
    """
    if radius_m <= 0.0:
        return np.zeros(1), np.zeros(1), np.ones(1)
    rho = np.sqrt((np.arange(rings) + 0.5) / rings) * radius_m
    ang = 2.0 * math.pi * (np.arange(angles) + 0.5) / angles
    rr, aa = np.meshgrid(rho, ang, indexing="ij")
    return (rr * np.cos(aa)).ravel(), (rr * np.sin(aa)).ravel(), np.ones(rr.size)


def render_flat(m: float, *, width: int = 512, height: int = 512, deg_per_px: float = 0.0246,
                distance_m: float = 1.16, light_radius_m: float = 0.0, supersample: Optional[int] = None,
                light_rings: int = 24, light_angles: int = 8, model: str = "beckmann",
                physical: bool = False, ior: float = 1.5, white_reflectance: float = 1.0,
                amplitude: float = 1.0, m_v: Optional[float] = None, angle_deg: float = 0.0) -> np.ndarray:
    """Reference image (height, width), float64, of a flat sample of roughness ``m``.

    ``supersample`` S (sub-pixels per axis; default: enough that the midpoint rule's missing
    1/(12 S²) px² of blur variance moves m by < 5e-5) and the light's ``light_rings`` ×
    ``light_angles`` set the integration. Pixels whose lobe is below 1e-16 of the peak even at
    the nearest angle the blurs reach are exactly 0. ``m_v``: the anisotropic Beckmann lobe
    (:func:`beckmann_anisotropic`) with m_u = ``m`` along ``angle_deg`` from +x (image right)
    towards +y (image up); not with ``physical``.

    Example
    -------
    >>> img = render_flat(0.011236, width=64, height=64)      # doctest: +SKIP
    >>> img.max() <= 1 / 0.011236 ** 2                           # doctest: +SKIP
    True
    """
    lobe = LOBES[model]
    rad = math.radians(deg_per_px)
    f_px = 1.0 / math.tan(rad)
    sigma_px = (m if m_v is None else min(m, m_v)) / math.sqrt(2.0) / rad
    if supersample is None:
        # bias of m from the missing variance ≈ 1/(24 σ² S²): keep it below 5e-5
        supersample = int(min(max(math.ceil(math.sqrt(1.0 / (24.0 * sigma_px ** 2 * 5e-5))), 1), 24))
    s = supersample
    sub = (np.arange(s) + 0.5) / s - 0.5
    sx, sy = (g.ravel() for g in np.meshgrid(sub, sub, indexing="xy"))
    la, lb, lw = _disc(light_radius_m, light_rings, light_angles)

    ys, xs = np.mgrid[0:height, 0:width].astype(np.float64)
    u_c = xs - 0.5 * (width - 1)
    v_c = 0.5 * (height - 1) - ys
    # Which pixels can see any of the lobe: angle of the pixel centre minus the blurs' reach.
    reach = (0.5 * math.atan(light_radius_m / distance_m) / rad + 1.0) * rad
    near = np.maximum(np.arctan(np.hypot(u_c, v_c) / f_px) - reach, 0.0)
    m_wide = m if m_v is None else max(m, m_v)  # the widest axis decides which pixels see the lobe
    active = np.nonzero(lobe(np.tan(near) ** 2, m_wide) > 1e-16 * lobe(np.zeros(1), m_wide)[0])
    out = np.zeros((height, width))
    iy, ix = active
    per_pixel = sx.size * la.size
    step = max(1, _CHUNK // per_pixel)
    for a in range(0, iy.size, step):
        py, px = iy[a:a + step], ix[a:a + step]
        # surface points of the sub-pixel rays: (u, v, −f) from (0, 0, d) meets z = 0 at t = d/f
        u = u_c[py, px][:, None] + sx[None, :]
        v = v_c[py, px][:, None] - sy[None, :]
        p = np.stack([u * distance_m / f_px, v * distance_m / f_px], axis=-1)  # (n, S², 2), z = 0
        vec_v = np.concatenate([-p, np.full(p.shape[:-1] + (1,), distance_m)], axis=-1)
        vec_v /= np.linalg.norm(vec_v, axis=-1, keepdims=True)
        # light points (a, b, d): the disc lies in the plane z = d, facing straight down
        lx = la[None, None, :] - p[..., 0:1]
        ly = lb[None, None, :] - p[..., 1:2]
        dist2 = lx * lx + ly * ly + distance_m * distance_m
        dist = np.sqrt(dist2)
        lz = distance_m / dist
        lx, ly = lx / dist, ly / dist
        hx = lx + vec_v[..., 0:1]
        hy = ly + vec_v[..., 1:2]
        hz = lz + vec_v[..., 2:3]
        tan2 = (hx * hx + hy * hy) / (hz * hz)
        if m_v is None:
            val = lobe(tan2, m)
        else:
            val = beckmann_anisotropic(hx / hz, hy / hz, m, m_v, math.radians(angle_deg))
        if physical:
            hn = np.sqrt(hx * hx + hy * hy + hz * hz)
            c_lh = (lx * hx + ly * hy + lz * hz) / hn
            tan2_l = (lx * lx + ly * ly) / (lz * lz)
            cos_v = vec_v[..., 2:3]
            tan2_v = (vec_v[..., 0:1] ** 2 + vec_v[..., 1:2] ** 2) / cos_v ** 2
            g2 = 1.0 / (1.0 + smith_lambda_beckmann(tan2_l, m) + smith_lambda_beckmann(tan2_v, m))
            val = val * fresnel_unpolarized(c_lh, ior) * g2 / (4.0 * lz * cos_v * white_reflectance)
        # solid angle of each light point: cos θ_e dA / dist², cos θ_e = d / dist
        w = lw[None, None, :] * lz / dist2
        lit = np.sum(val * w, axis=-1) / np.sum(w, axis=-1)
        out[py, px] = amplitude * lit.mean(axis=-1)
    return out
