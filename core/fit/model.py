"""Forward model of the flat capture: what a pixel of the paper's Fig. 9 setup records.

A pixel at (x, y) sees a patch of the flat sample; the light is a disc or sphere of radius
``r`` (or a point). The recorded value is the average over the pixel's area and over the
light's area of the specular lobe evaluated at the exact half-vector of each (point on
the sample, point on the light) pair, times an amplitude, plus an optional constant:

``I(x, y) = A · ∬ g(tan²φ_h(p, l)) dp dl + c``

with ``g`` one of the lobes below. Both integrals are Gauss-type quadratures
(:func:`core.capture.geometry.footprint_offsets`, :func:`core.capture.geometry.disk_rule`) whose order
is picked from the ratio of each blur to the lobe width (:func:`quadrature_orders`).
The tables of tan² (which do not depend on m) are built once per fit; each evaluation of
the model for a new m is then one vectorized pass over them.

Lobes (parameter p):

* ``beckmann`` — eq. 10, p = m; ``ggx`` — eq. 11, p = m;
* ``phong`` — eq. 8, p = exponent, θ = 2φ_h; ``gaussian`` — eq. 9, p in 1/rad², θ = 2φ_h.
  θ (mirror direction vs. view) equals 2φ_h exactly when light and camera are
  co-located, the paper's setup.
* physical amplitude (Beckmann and GGX): the lobe is multiplied by
  ``F(l·h)/F0 · G2 / (4 cos θ_l cos θ_v ρ_white)`` so that the amplitude is F0 itself
  (image normalized by a white Lambertian reference of reflectance ρ_white).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike

from ..capture import geometry as geo
from ..optics import microfacet as mf

#: The lobes a flat fit can use: the registry of :mod:`urushi.core.optics.microfacet`.
MODELS = tuple(mf.LOBES)

#: Table entries (samples × quadrature points) per chunk when building tables (bounds memory for big fits).
_CHUNK_ENTRIES = 1_500_000


@dataclasses.dataclass(frozen=True)
class Capture:
    """The flat capture (docs/design.md): pinhole camera straight above the sample.

    Attributes
    ----------
    width, height
        Image size in pixels.
    deg_per_px
        Angle of the central pixel (degrees).
    distance_m
        Camera–sample distance (m); the light is co-located unless ``light_position_m``.
    light_radius_m
        Radius of the light (m); 0 for a point light.
    light_shape
        ``"disk"`` or ``"sphere"``.
    light_position_m
        Light centre (m) when it is not at the camera.
    """

    width: int
    height: int
    deg_per_px: float
    distance_m: float = 1.16
    light_radius_m: float = 0.0
    light_shape: str = "disk"
    light_position_m: Optional[Tuple[float, float, float]] = None

    @property
    def rad_per_px(self) -> float:
        """Angle of the central pixel in radians."""
        return math.radians(self.deg_per_px)

    @property
    def light_center(self) -> np.ndarray:
        """Light centre (m)."""
        if self.light_position_m is not None:
            return np.asarray(self.light_position_m, dtype=np.float64)
        return geo.camera_position(self.distance_m)

    @property
    def colocated(self) -> bool:
        """Camera and light at the same point (h ∝ v, no light-side normalization)."""
        return self.light_position_m is None and self.light_radius_m <= 0.0

    def light_blur_px(self) -> float:
        """Radius of the light's blur in half-vector space, in pixels (≈ r / (2 d))."""
        d = float(np.linalg.norm(self.light_center))
        return 0.5 * math.atan2(self.light_radius_m, d) / self.rad_per_px


@dataclasses.dataclass(frozen=True)
class Quadrature:
    """Orders of the pixel-footprint and light-area rules (1, 1, 1 = point evaluation)."""

    footprint: int = 1
    light_rings: int = 1
    light_angles: int = 1


def quadrature_orders(sigma_px: float, light_blur_px: float, footprint: bool, light: bool,
                      boost: float = 1.0) -> Quadrature:
    """Rule orders for a lobe of standard deviation ``sigma_px`` (px).

    The error of an n-point Gauss rule on a blur of size b over a lobe of width σ falls
    like (b/σ)^(2n); one point per axis already gets the variance of the blur right
    (2×2 footprint, 1 ring × 4 light points). ``boost`` > 1 asks for more (the synthetic
    generator uses 2 so that it is more exact than the fit it checks).
    """
    s = max(sigma_px, 1e-3)
    fp = 1
    if footprint:
        ratio = boost * 0.5 / s
        fp = 2 if ratio < 0.15 else 3 if ratio < 0.4 else int(min(2 + math.ceil(3 * ratio), 8))
    rings, angles = 1, 1
    if light and light_blur_px > 0:
        ratio = boost * light_blur_px / s
        if ratio < 0.1:
            rings, angles = 1, 4
        elif ratio < 0.3:
            rings, angles = 2, 6
        else:
            rings = int(min(2 + math.ceil(3 * ratio), 10))
            angles = 2 * rings + 2
    return Quadrature(fp, rings, angles)


@dataclasses.dataclass(frozen=True)
class Tables:
    """Per-sample quadrature tables, shape (n, Q); weights (Q,) sum to 1.

    ``tan2_h`` always; ``tan2_l`` … ``inv_cos`` only for the physical amplitude and
    ``slope_x``, ``slope_y`` (the half-vector's slopes ``h_x/h_z``, ``h_y/h_z`` in the
    normal's frame, x towards world +x, for the anisotropic fit) only on request (else ``None``).
    """

    tan2_h: np.ndarray
    weights: np.ndarray
    tan2_l: Optional[np.ndarray] = None
    tan2_v: Optional[np.ndarray] = None
    fresnel_ratio: Optional[np.ndarray] = None
    inv_cos: Optional[np.ndarray] = None
    slope_x: Optional[np.ndarray] = None
    slope_y: Optional[np.ndarray] = None


def build_tables(capture: Capture, x: ArrayLike, y: ArrayLike, normal: ArrayLike, quad: Quadrature,
                 physical: bool = False, ior: float = 1.5, slopes: bool = False) -> Tables:
    """Quadrature tables for sample positions ``x, y`` (px), each of shape (n,) or (n, D).

    A trailing axis D of ``x, y`` (e.g. several directions at one radius of a profile) is
    averaged with equal weights, like the footprint and light points. ``slopes``: also the
    half-vector's slope components (:attr:`Tables.slope_x`, :attr:`Tables.slope_y`).
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.ndim == 1:
        x, y = x[:, None], y[:, None]
    n, d = x.shape
    dx, dy, wf = geo.footprint_offsets(quad.footprint)
    lights, wl = geo.light_samples(capture.light_center, capture.light_radius_m, quad.light_rings,
                                   quad.light_angles, capture.light_shape)
    weights = (np.full(d, 1.0 / d)[:, None, None] * wf[None, :, None] * wl[None, None, :]).ravel()
    q = weights.size
    nrm = np.asarray(normal, dtype=np.float64)
    nrm = nrm / np.linalg.norm(nrm)
    # tan² about the normal from components in the normal's frame (cheaper than cross products).
    e1, e2, _ = geo.camera_basis(-nrm, world_up=(0.0, 1.0, 0.0) if abs(nrm[1]) < 0.9 else (1.0, 0.0, 0.0))
    # −e1 ≈ +x for a normal near +z (camera_basis's right of −n is −x): slopes keep world x.
    frame = np.stack([-e1, e2, nrm])

    level = nrm[0] == 0.0 and nrm[1] == 0.0

    def tan2(vec: np.ndarray) -> np.ndarray:
        local = vec if level else vec @ frame.T
        return mf.tan2_from_components(local[..., 0], local[..., 1], local[..., 2])

    def local_slopes(vec: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        local = vec if level else vec @ frame.T
        return local[..., 0] / local[..., 2], local[..., 1] / local[..., 2]

    cam = geo.camera_position(capture.distance_m)
    keys = ("tan2_h",) + (("tan2_l", "tan2_v", "fresnel_ratio", "inv_cos") if physical else ())
    out = {k: np.empty((n, q)) for k in keys + (("slope_x", "slope_y") if slopes else ())}
    f0 = float(mf.f0_from_ior(ior))
    step = max(1, _CHUNK_ENTRIES // q)
    for a in range(0, n, step):
        b = min(a + step, n)
        px = x[a:b, :, None] + dx[None, None, :]
        py = y[a:b, :, None] + dy[None, None, :]
        pts = geo.flat_points(capture.width, capture.height, capture.deg_per_px, capture.distance_m, px, py)
        v = cam - pts
        v = v / np.sqrt(np.sum(v * v, axis=-1, keepdims=True))
        if capture.colocated:
            h = v[..., None, :]  # h ∝ v exactly; skip normalizing a sum of equal vectors
            l = h
        else:
            l = lights - pts[..., None, :]
            l = l / np.sqrt(np.sum(l * l, axis=-1, keepdims=True))
            h = v[..., None, :] + l
        shape = (b - a, q)
        out["tan2_h"][a:b] = np.broadcast_to(tan2(h), (b - a, d, dx.size, wl.size)).reshape(shape)
        if slopes:
            for key, sl in zip(("slope_x", "slope_y"), local_slopes(h)):
                out[key][a:b] = np.broadcast_to(sl, (b - a, d, dx.size, wl.size)).reshape(shape)
        if physical:
            full = (b - a, d, dx.size, wl.size, 3)
            vv, ll = np.broadcast_to(v[..., None, :], full), np.broadcast_to(l, full)
            hu = vv + ll
            hu = hu / np.sqrt(np.sum(hu * hu, axis=-1, keepdims=True))
            cos_l = np.sum(ll * nrm, axis=-1)
            cos_v = np.sum(vv * nrm, axis=-1)
            out["tan2_l"][a:b] = tan2(ll).reshape(shape)
            out["tan2_v"][a:b] = tan2(vv).reshape(shape)
            out["fresnel_ratio"][a:b] = (mf.fresnel_dielectric(np.sum(ll * hu, axis=-1), ior) / f0).reshape(shape)
            out["inv_cos"][a:b] = (1.0 / (4.0 * cos_l * cos_v)).reshape(shape)
    return Tables(weights=weights, **out)


def width_to_param(model: str, m_equiv: ArrayLike) -> np.ndarray:
    """Parameter of ``model`` whose lobe matches a Beckmann lobe of roughness ``m_equiv`` near
    its peak (:attr:`urushi.core.optics.microfacet.Lobe.from_width`): Beckmann/GGX ``m``;
    Phong ``1/(2m²)``; Gaussian ``1/(4m²)`` (θ = 2φ)."""
    return mf.get_lobe(model).from_width(np.asarray(m_equiv, dtype=np.float64))


def lobe(model: str, tan2: np.ndarray, p: float, with_derivative: bool = False,
         m_free: Optional[np.ndarray] = None) -> Tuple[np.ndarray, Optional[np.ndarray]]:
    """Lobe values g(tan²φ_h; p) of the registry's lobe ``model`` and, optionally, ∂g/∂p (analytic).

    ``m_free``: the lobe's m-free log part of ``tan2`` (:attr:`urushi.core.optics.microfacet.Lobe.m_free`),
    computed once by a caller that evaluates many p on the same tables (Beckmann: the logs).
    """
    lb = mf.get_lobe(model)
    g = lb.paper(tan2, p) if m_free is None else lb.paper_prepared(tan2, p, m_free)
    return g, (lb.d_paper_dp(tan2, p) if with_derivative else None)


def evaluate(model: str, tables: Tables, p: float, physical: bool = False, white_reflectance: float = 1.0,
             with_derivative: bool = False, m_free: Optional[np.ndarray] = None
             ) -> Tuple[np.ndarray, Optional[np.ndarray]]:
    """Quadrature average of the lobe (times the physical factor) per sample, and ∂/∂p (``m_free``: see :func:`lobe`)."""
    g, dg = lobe(model, tables.tan2_h, p, with_derivative, m_free)
    if physical:
        lb = mf.get_lobe(model)
        if not lb.microfacet:
            raise ValueError(f"the physical amplitude needs a microfacet model (beckmann or ggx), not {model!r}")
        lam_l, lam_v = lb.smith_lambda(tables.tan2_l, p), lb.smith_lambda(tables.tan2_v, p)
        dlam = (lb.d_smith_lambda_dp(tables.tan2_l, p) + lb.d_smith_lambda_dp(tables.tan2_v, p)
                if with_derivative else None)
        g2 = mf.smith_g2_height_correlated(lam_l, lam_v)
        factor = tables.fresnel_ratio * tables.inv_cos / white_reflectance
        if with_derivative:
            dg = factor * (dg * g2 - g * g2 * g2 * dlam)
        g = g * g2 * factor
    val = g @ tables.weights
    return val, (dg @ tables.weights if with_derivative else None)
