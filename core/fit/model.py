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

#: Table entries (samples × quadrature points) per block of the table build, the evaluations and the
#: eq. 12 grid: bounds memory for big fits, and a block's few arrays (≲ 1 MB) stay in the CPU cache,
#: which on a loaded machine halves the time of these memory-bound passes.
_BLOCK_ENTRIES = 32_768


@dataclasses.dataclass(frozen=True)
class FlatGeometry:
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
            # 2 + ⌈1.8 ratio⌉ rings (Gauss–Legendre in ρ², already converged: m moves < 5e-9 against
            # 2 + ⌈3 ratio⌉, tests/core/test_fit.py::test_light_rule_converged); angles ≡ 2 (mod 4) so
            # the half-step stagger between rings and the profile's four diagonals do not repeat one
            # another's angles (a multiple of 4 would put them on the same spokes).
            rings = int(min(2 + math.ceil(1.8 * ratio), 10))
            angles = 2 * rings + 2
            angles += 2 if angles % 4 == 0 else 0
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


def build_tables(capture: FlatGeometry, x: ArrayLike, y: ArrayLike, normal: ArrayLike, quad: Quadrature,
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
    # Everything in the normal's frame (e1, e2, n), rotated once: tan² is then (x² + y²)/z² of the
    # components and cos = z, with no per-entry rotation or cross product.
    e1, e2, _ = geo.camera_basis(-nrm, world_up=(0.0, 1.0, 0.0) if abs(nrm[1]) < 0.9 else (1.0, 0.0, 0.0))
    # −e1 ≈ +x for a normal near +z (camera_basis's right of −n is −x): the slopes keep world x.
    frame = np.eye(3) if nrm[0] == 0.0 and nrm[1] == 0.0 else np.stack([-e1, e2, nrm])
    cam = frame @ geo.camera_position(capture.distance_m)
    lights_l = lights @ frame.T
    keys = ("tan2_h",) + (("tan2_l", "tan2_v", "fresnel_ratio", "inv_cos") if physical else ())
    out = {k: np.empty((n, q)) for k in keys + (("slope_x", "slope_y") if slopes else ())}
    f0 = float(mf.f0_from_ior(ior))
    step = max(1, _BLOCK_ENTRIES // q)
    for a in range(0, n, step):
        b = min(a + step, n)
        px = x[a:b, :, None] + dx[None, None, :]
        py = y[a:b, :, None] + dy[None, None, :]
        pts = geo.flat_points(capture.width, capture.height, capture.deg_per_px, capture.distance_m, px, py)
        ploc = pts.reshape(-1, 3) @ frame.T  # the points in the normal's frame
        v = cam - ploc
        v /= np.sqrt(np.sum(v * v, axis=-1, keepdims=True))  # (P, 3), P = points of the chunk
        if capture.colocated:
            h = [v[:, k:k + 1] for k in range(3)]  # h ∝ v exactly; one light point
            l = h
        else:
            l = [lights_l[None, :, k] - ploc[:, k:k + 1] for k in range(3)]  # (P, L) each
            inv = 1.0 / np.sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2])
            l = [c * inv for c in l]
            h = [v[:, k:k + 1] + l[k] for k in range(3)]
        shape = (b - a, q)
        out["tan2_h"][a:b] = np.broadcast_to(mf.tan2_from_components(*h), (v.shape[0], wl.size)).reshape(shape)
        if slopes:
            out["slope_x"][a:b] = np.broadcast_to(h[0] / h[2], (v.shape[0], wl.size)).reshape(shape)
            out["slope_y"][a:b] = np.broadcast_to(h[1] / h[2], (v.shape[0], wl.size)).reshape(shape)
        if physical:
            _physical_entries(out, slice(a, b), shape, [v[:, k:k + 1] for k in range(3)], l, ior, f0)
    return Tables(weights=weights, **out)


def _physical_entries(out: dict, rows: slice, shape: Tuple[int, int], v: list, l: list, ior: float,
                      f0: float) -> None:
    """Fill the physical-amplitude tables of ``rows`` from view and light directions (unit, normal frame)."""
    full = np.broadcast_shapes(v[0].shape, l[0].shape)
    vv = [np.broadcast_to(c, full) for c in v]
    ll = [np.broadcast_to(c, full) for c in l]
    hu = [vv[k] + ll[k] for k in range(3)]
    inv = 1.0 / np.sqrt(hu[0] * hu[0] + hu[1] * hu[1] + hu[2] * hu[2])
    l_dot_h = (ll[0] * hu[0] + ll[1] * hu[1] + ll[2] * hu[2]) * inv
    out["tan2_l"][rows] = mf.tan2_from_components(*ll).reshape(shape)
    out["tan2_v"][rows] = mf.tan2_from_components(*vv).reshape(shape)
    out["fresnel_ratio"][rows] = (mf.fresnel_dielectric(l_dot_h, ior) / f0).reshape(shape)
    out["inv_cos"][rows] = (1.0 / (4.0 * ll[2] * vv[2])).reshape(shape)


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
    if not (physical or with_derivative) and m_free is not None:  # the searches' case: block by block
        lb = mf.get_lobe(model)
        t, rows = tables.tan2_h, max(1, _BLOCK_ENTRIES // tables.tan2_h.shape[1])
        val = np.empty(t.shape[0])
        for a in range(0, t.shape[0], rows):
            val[a:a + rows] = lb.paper_prepared(t[a:a + rows], p, m_free[a:a + rows]) @ tables.weights
        return val, None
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


def beckmann_integer_grid(tables: Tables, inverse_m: np.ndarray, m_free: np.ndarray) -> np.ndarray:
    """Quadrature averages of the paper's Beckmann lobe (eq. 10) at m = 1/i for consecutive integers i.

    The grid of eq. 12 evaluates ``f = i² (1 + t)² exp(−t i²)`` at every i of a run; along it
    ``exp(−t i²)`` follows from the previous i by two multiplies per table entry
    (``exp(−t (i+1)²) = exp(−t i²) · exp(−t (2i+1))``, and that factor times ``exp(−2t)``),
    so only the first i costs exponentials. The rounding grows by about one ulp per step
    (≈ 1e-14 relative over a grid of 25); an entry that underflows stays 0, as the exact value would.

    Parameters
    ----------
    tables
        The fit's tables (``tan2_h``, ``weights``).
    inverse_m
        Consecutive integers i (1/m), increasing.
    m_free
        ``2 log(1 + tan²)`` of ``tables.tan2_h`` (:attr:`urushi.core.optics.microfacet.Lobe.m_free`).

    Returns
    -------
    np.ndarray
        (len(inverse_m), n): row k is ``evaluate("beckmann", tables, 1 / inverse_m[k])[0]``.

    Examples
    --------
    >>> t = Tables(tan2_h=np.array([[1e-6, 4e-6]]), weights=np.array([0.5, 0.5]))
    >>> mfree = 2 * np.log1p(t.tan2_h)
    >>> bool(np.allclose(beckmann_integer_grid(t, np.arange(300, 303), mfree)[2],
    ...                  evaluate("beckmann", t, 1 / 302)[0], rtol=1e-13))
    True
    """
    ii = np.asarray(inverse_m, dtype=np.int64)
    if ii.size == 0:
        return np.empty((0, tables.tan2_h.shape[0]))
    if np.any(np.diff(ii) != 1) or ii[0] < 1:
        raise ValueError("beckmann_integer_grid needs consecutive integers i ≥ 1")
    t, w = tables.tan2_h, tables.weights
    i0 = float(ii[0])
    out = np.empty((ii.size, t.shape[0]))
    sq = (ii * ii).astype(np.float64)
    rows = max(1, _BLOCK_ENTRIES // t.shape[1])
    with np.errstate(under="ignore"):
        for a in range(0, t.shape[0], rows):
            tc = t[a:a + rows]
            e = np.exp(m_free[a:a + rows] - tc * (i0 * i0))
            step = np.exp(tc * -(2.0 * i0 + 1.0))
            step_ratio = np.exp(tc * -2.0)
            for k in range(ii.size):
                out[k, a:a + rows] = e @ w
                if k + 1 < ii.size:
                    e *= step
                    step *= step_ratio
    out *= sq[:, None]
    return out

