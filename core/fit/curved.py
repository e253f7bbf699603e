"""Beckmann roughness m from a photo of a curved object (paper §6.2), two ways.

The paper renders the scanned object with varying m and keeps the m whose highlight
profile, taken orthogonally to the highlight line (Fig. 19), matches the photo. Here:

``render`` (the paper's method)
    A bounded Brent search (golden section with parabolic steps) on log m; every
    evaluation is one Cycles render (``render_fn(m)``, supplied by ``addon``). Every
    render's m and error are reported.
``analytic``
    The geometry is rendered once (shading normals, positions and light visibility per
    sub-pixel sample, :class:`Geometry`); the Cook–Torrance specular term (eq. 14,
    :func:`urushi.core.optics.microfacet.cook_torrance_specular`) is then evaluated in numpy for
    any m, box-averaged over each pixel, and fitted with the same search; one full render
    at the final m verifies it (done by the caller, compared by :func:`verify`).

Both fit ``photo ≈ A · S(m) + B · L + C`` on the fit region, where S is the specular
image, L the Lambertian image of the same scene (the diffuse colour around the highlight,
so that it cannot bias m) and C an optional offset; for each m the linear coefficients
come in closed form (variable projection, :mod:`urushi.core.fit.varpro`, the flat fit's
estimator), so the search is 1-D. ``amplitude="free"`` (default)
fits A, so any linear HDR photo works; ``"absolute"`` fixes A to the photo's units when it
was normalized by a white Lambertian reference (``A = 1 / L_white``, :func:`white_reference`).

Pixel values of the model are in the units of a Cycles render whose point light has
radiant intensity 1 W/sr (``addon.scenes.LIGHT_POWER_W``): ``L = f_s (n·l) V / r²``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence

import numpy as np
from scipy import ndimage, sparse

from ..optics import microfacet as mf
from ..capture.description import Capture
from ..util.errors import UrushiInputError
from . import varpro
from ..util.progress import ProgressCallback, report
from ..util.results import ResultMixin

#: Rec.709 luminance weights: the fit works on luminance (the specular term is white).
LUMA = np.array([0.2126, 0.7152, 0.0722])

AMPLITUDES = ("free", "absolute")
BACKGROUNDS = ("auto", "diffuse", "offset", "none")
PROFILES = ("line", "mask")
METHODS = ("analytic", "render")

#: Default search interval of m (the paper's curved objects: 0.025-0.030).
M_BOUNDS = (1e-3, 0.3)


def luminance(image: np.ndarray) -> np.ndarray:
    """(H, W) luminance of an (H, W), (H, W, 3) or (H, W, 4) linear image (alpha ignored)."""
    img = np.asarray(image, dtype=np.float64)
    if img.ndim == 2:
        return img
    if img.ndim == 3 and img.shape[2] >= 3:
        return img[..., :3] @ LUMA
    raise UrushiInputError(f"image of shape {img.shape}: need (H, W) or (H, W, 3/4)")


def white_reference(capture: Capture) -> float:
    """Radiance of a white Lambertian plate at the origin (normal +Z) under the capture's light
    of 1 W/sr: ``cos θ_l / (π d_l²)`` — what a photo normalized by a white reference divides by."""
    d = capture.light_distance_mm * 1e-3
    return math.cos(math.radians(capture.light_tilt_deg)) / (math.pi * d * d)


# --------------------------------------------------------------------------- geometry (analytic)

#: Smith Λ of Beckmann is below 1e-18 for a = cot θ / m ≥ 6 (Λ ≈ e^(−a²) / (4 a³ √π)): those
#: samples (all but grazing ones) keep G = 1 and skip the erfcx.
_LAMBDA_NEGLIGIBLE_A = 6.0


def pixel_weights(n_px: int, supersample: int) -> sparse.csr_matrix:
    """(n_px, n_px·s) weights that turn s point samples per pixel (at the sub-pixel centres,
    spacing h = 1/s px) into the box average over each pixel, to O(h⁴).

    The plain mean of the samples is the midpoint rule, whose error is ``−(h²/24)(f'(b) −
    f'(a))`` per pixel [a, b] (Euler–Maclaurin): 2.5 % of m at s = 4 for a highlight
    narrower than a pixel. The correction adds that term back with ``f'`` at each pixel edge
    from the two samples across it, ``(f_out − f_in)/h`` — a stencil reaching one sample
    into each neighbour, weights ±1/(24 s). At the ends of the sampled strip, where no
    outside sample exists, the edge keeps the midpoint rule (the fit region ends where the
    highlight has faded).
    """
    s = int(supersample)
    n = n_px * s
    rows = np.repeat(np.arange(n_px), s)
    data = [np.full(n, 1.0 / s)]
    ri, ci = [rows], [np.arange(n)]
    c = 1.0 / (24.0 * s)
    edges = np.arange(1, n_px) * s                     # first sample of each pixel but the first
    for pix, sign in ((np.arange(n_px - 1), 1.0), (np.arange(1, n_px), -1.0)):
        # Right edge of pixel i (+f'(b)) and left edge of pixel i+1 (−f'(a)): the same edge.
        ri += [pix, pix]
        ci += [edges, edges - 1]
        data += [np.full(n_px - 1, sign * c), np.full(n_px - 1, -sign * c)]
    return sparse.csr_matrix((np.concatenate(data), (np.concatenate(ri), np.concatenate(ci))), shape=(n_px, n))


@dataclass(frozen=True)
class Geometry(ResultMixin):
    """Per-sample geometry of one render, ``supersample``² point samples per pixel.

    Attributes
    ----------
    normal, position
        (H·s, W·s, 3) unit shading normals and world positions [m] of the first hit.
    visibility
        (H·s, W·s) fraction of the light visible from the point (0 in shadow).
    coverage
        (H·s, W·s) bool, True where the sample hits the object.
    camera, light
        Camera and light positions [m].
    supersample
        Samples per pixel along each axis.
    border_px
        ``(x0, y0, x1, y1)`` pixel rectangle of the image these samples cover.
    """

    normal: np.ndarray = field(metadata={"json": False})
    position: np.ndarray = field(metadata={"json": False})
    visibility: np.ndarray = field(metadata={"json": False})
    coverage: np.ndarray = field(metadata={"json": False})
    camera: np.ndarray = field(metadata={"json": False})
    light: np.ndarray = field(metadata={"json": False})
    supersample: int = 1
    border_px: tuple[int, int, int, int] = (0, 0, 0, 0)

    @property
    def shape_px(self) -> tuple[int, int]:
        """(H, W) pixels covered."""
        s = self.supersample
        return self.coverage.shape[0] // s, self.coverage.shape[1] // s

    def pooling(self) -> sparse.csr_matrix:
        """(H·W, H·s·W·s) sparse map from samples (row-major) to pixel box averages
        (:func:`pixel_weights` along each axis)."""
        h, w = self.shape_px
        return sparse.kron(pixel_weights(h, self.supersample), pixel_weights(w, self.supersample), format="csr")

    def pixel_mean(self, samples: np.ndarray) -> np.ndarray:
        """Box-average ``samples`` (H·s, W·s) over each pixel (H, W): what a camera pixel integrates."""
        h, w = self.shape_px
        s = self.supersample
        wy, wx = pixel_weights(h, s), pixel_weights(w, s)
        return np.asarray((wx @ (wy @ samples[:h * s, :w * s]).T).T)

    def _directions(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        to_l = self.light[None, None, :] - self.position
        to_v = self.camera[None, None, :] - self.position
        r2 = np.sum(to_l * to_l, axis=-1)
        l = to_l / np.sqrt(r2)[..., None]
        v = to_v / np.linalg.norm(to_v, axis=-1, keepdims=True)
        return l, v, r2, np.sum(self.normal * l, axis=-1)

    def specular_model(self, ior: float = 1.5) -> "SpecularModel":
        """The specular image as a function of m, with every m-independent term computed once."""
        return SpecularModel.from_geometry(self, ior)

    def specular(self, m: float, ior: float = 1.5) -> np.ndarray:
        """(H, W) specular radiance ``f_s(m) (n·l) V / r²`` (light of 1 W/sr), box-averaged."""
        return self.specular_model(ior)(m)

    def lambert(self) -> np.ndarray:
        """(H, W) radiance of a white Lambertian surface, ``(n·l) V / (π r²)``, box-averaged."""
        _, _, r2, nl = self._directions()
        return self.pixel_mean(np.where(self.coverage, np.maximum(nl, 0.0) * self.visibility / (math.pi * r2), 0.0))


@dataclass(frozen=True)
class SpecularModel:
    """``m ↦`` box-averaged specular image of a :class:`Geometry`, for a fast 1-D search.

    Eq. 14 per sample is ``f_s (n·l) V / r² = F D G V / (4 (n·v) r²)``. Only the Beckmann
    NDF ``D`` and the Smith term ``G`` depend on m, so the tan²θ of the half-vector, light
    and view directions (from components), the Fresnel factor, ``V / (4 (n·v) r²)`` and the
    m-free part of ``log D`` are computed once, on the samples that can contribute (object
    hit, lit, facing the camera). Each evaluation is then one exponential per sample,
    ``D = exp(ln D(1) + tan²θ_h − tan²θ_h/m² − 2 ln m)``
    (:func:`urushi.core.optics.microfacet.log_beckmann_ndf` at m = 1 shifted to m), the Smith term
    (:func:`urushi.core.optics.microfacet.smith_lambda_beckmann`) only where it is not 1 to double
    precision (a = cot θ / m < 6), and a sparse product that box-averages the samples to
    pixels (:func:`pixel_weights`).

    Attributes
    ----------
    shape_px
        (H, W) of the image it returns.
    pixels
        Flat indices (into H·W) of the pixels it computes; the others are returned as 0
        (see :meth:`restrict`).
    """

    shape_px: tuple[int, int]
    pixels: np.ndarray
    pooling: sparse.csr_matrix          # (len(pixels), n) samples → pixels
    log_amplitude: np.ndarray           # (n,) ln(F V / (4 (n·v) r²)) + ln D(m = 1) + tan²θ_h
    tan2_h: np.ndarray
    tan2_lv_max: np.ndarray             # (n,) max(tan²θ_l, tan²θ_v): where Smith Λ matters
    tan2_l: np.ndarray
    tan2_v: np.ndarray

    @classmethod
    def from_geometry(cls, geometry: Geometry, ior: float = 1.5) -> "SpecularModel":
        g = geometry
        l, v, r2, nl = g._directions()
        n = g.normal
        nv = np.sum(n * v, axis=-1)
        h = l + v
        lh = np.sum(l * h, axis=-1) / np.sqrt(np.sum(h * h, axis=-1))
        t_h = mf.tan2_about(h, n)
        fres = mf.fresnel_dielectric(lh, ior)
        with np.errstate(divide="ignore", invalid="ignore"):
            amp = fres * g.visibility / (4.0 * nv * r2)
        hh, ww = g.shape_px
        s = g.supersample
        live = g.coverage & (nl > 0.0) & (nv > 0.0) & (amp > 0.0) & np.isfinite(amp) & np.isfinite(t_h)
        idx = np.flatnonzero(live[:hh * s, :ww * s])

        def crop(a: np.ndarray) -> np.ndarray:
            """The contributing samples of a (H·s, W·s) array, flat, in pooling order."""
            return a[:hh * s, :ww * s].ravel()[idx]

        t_h, t_l, t_v = crop(t_h), crop(mf.tan2_about(l, n)), crop(mf.tan2_about(v, n))
        log_amp = np.log(crop(amp)) + mf.log_beckmann_ndf(t_h, 1.0) + t_h
        return cls(shape_px=(hh, ww), pixels=np.arange(hh * ww), pooling=g.pooling()[:, idx].tocsr(),
                   log_amplitude=log_amp, tan2_h=t_h, tan2_lv_max=np.maximum(t_l, t_v), tan2_l=t_l, tan2_v=t_v)

    def restrict(self, pixels: np.ndarray) -> "SpecularModel":
        """The same model computing only ``pixels`` ((H, W) bool) and the samples they use."""
        keep = np.flatnonzero(np.asarray(pixels, bool).ravel()[self.pixels])
        pool = self.pooling[keep]
        cols = np.unique(pool.indices)
        return SpecularModel(shape_px=self.shape_px, pixels=self.pixels[keep], pooling=pool[:, cols].tocsr(),
                             log_amplitude=self.log_amplitude[cols], tan2_h=self.tan2_h[cols],
                             tan2_lv_max=self.tan2_lv_max[cols], tan2_l=self.tan2_l[cols], tan2_v=self.tan2_v[cols])

    def samples(self, m: float) -> np.ndarray:
        """Per-sample ``f_s (n·l) V / r²`` at Beckmann m."""
        m = float(m)
        with np.errstate(over="ignore", under="ignore"):
            vals = np.exp(self.log_amplitude - self.tan2_h / (m * m) - 2.0 * math.log(m))
        shadowed = np.flatnonzero(self.tan2_lv_max * (m * m * _LAMBDA_NEGLIGIBLE_A ** 2) > 1.0)
        if shadowed.size:
            vals[shadowed] *= mf.smith_g2_height_correlated(mf.smith_lambda_beckmann(self.tan2_l[shadowed], m),
                                                            mf.smith_lambda_beckmann(self.tan2_v[shadowed], m))
        return vals

    def __call__(self, m: float) -> np.ndarray:
        """(H, W) box-averaged specular image at Beckmann m (0 outside :attr:`pixels`)."""
        out = np.zeros(self.shape_px[0] * self.shape_px[1])
        out[self.pixels] = self.pooling @ self.samples(m)
        return out.reshape(self.shape_px)


#: Bias of m from the O(h⁴) pixel quadrature (:func:`pixel_weights`), measured on exact
#: spheres and cylinders (``tests/core/test_curved.py``): ``|Δm/m| ≈ K (ρ/s)⁴`` with ρ the
#: half-vector footprint of one pixel in units of m and s the samples per pixel axis
#: (ρ = 2.2: 0.24 %, 0.049 %, 0.016 % at s = 4, 6, 8, i.e. K = 0.026-0.028).
QUADRATURE_BIAS_K = 0.03


def pixel_footprint(geometry: Geometry, m: float) -> float:
    """ρ: how far the half-vector's slope (relative to the normal) moves across one pixel,
    in units of m, where the lobe is (tan θ_h < 3 m); the largest per-axis step, median.

    ρ ≪ 1: the highlight spans many pixels; ρ > 1: it is narrower than a pixel and the
    pixel quadrature needs more samples (:func:`supersample_for`).
    """
    l, v, _, _ = geometry._directions()
    h = l + v
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    q = h - geometry.normal                       # ≈ the slope vector for small θ_h
    ok = geometry.coverage & (mf.tan2_about(h, geometry.normal) < 9.0 * m * m)
    step = np.zeros(ok.shape)
    for axis in (0, 1):
        d = np.linalg.norm(np.diff(q, axis=axis), axis=-1)
        pad = [(0, 0), (0, 0)]
        pad[axis] = (0, 1)
        step = np.maximum(step, np.pad(d, pad, mode="edge"))
    if not ok.any():
        return 0.0
    return float(np.median(step[ok])) * geometry.supersample / m


def supersample_for(rho: float, bias: float = 1e-4, lo: int = 2, hi: int = 24) -> int:
    """Samples per pixel axis for a quadrature bias of m below ``bias``: ``ρ (K/bias)^¼``."""
    return int(min(hi, max(lo, math.ceil(rho * (QUADRATURE_BIAS_K / bias) ** 0.25))))


def geometry_from_passes(normal: np.ndarray, position: np.ndarray, diffuse_direct: np.ndarray,
                         alpha: np.ndarray, capture: Capture, supersample: int,
                         border_px: tuple[int, int, int, int]) -> Geometry:
    """Geometry from Cycles passes of a white Lambertian render that point-samples sub-pixels.

    The visibility is the Diffuse Direct pass divided by its unshadowed value
    ``(n·l)/(π r²)`` at each sample (a white Lambertian surface under a 1 W/sr light).
    """
    n = np.asarray(normal, dtype=np.float64)
    p = np.asarray(position, dtype=np.float64)
    length = np.linalg.norm(n, axis=-1)
    coverage = (np.asarray(alpha) > 0.5) & (length > 0.5)
    n = np.where(coverage[..., None], n / np.maximum(length, 1e-12)[..., None], 0.0)
    light = capture.light_position_m()
    to_l = light[None, None, :] - p
    r2 = np.sum(to_l * to_l, axis=-1)
    nl = np.sum(n * to_l, axis=-1) / np.sqrt(r2)
    expected = np.maximum(nl, 0.0) / (math.pi * r2)
    dd = np.asarray(diffuse_direct, dtype=np.float64)
    dd = dd.mean(axis=-1) if dd.ndim == 3 else dd
    with np.errstate(divide="ignore", invalid="ignore"):
        vis = np.where(expected > 0, np.clip(dd / expected, 0.0, 1.0), 0.0)
    return Geometry(normal=n, position=p, visibility=vis, coverage=coverage,
                    camera=capture.camera_position_m(), light=light, supersample=int(supersample),
                    border_px=tuple(int(b) for b in border_px))


# --------------------------------------------------------------------------- measurement and profile

@dataclass(frozen=True)
class Measurement(ResultMixin):
    """The photo, reduced to what the fit uses.

    Attributes
    ----------
    image
        (H, W) luminance of the photo inside ``border_px`` (cropped).
    valid
        (H, W) bool (A = 1 in the HDR image and finite).
    border_px
        ``(x0, y0, x1, y1)`` of the crop in the full photo.
    peak, floor
        Highlight maximum and robust floor (median of the crop's valid pixels).
    has_diffuse_floor
        Whether the floor exceeds ``floor_threshold`` of the peak.
    peak_xy
        Intensity-weighted highlight centre (column, row) in full-photo pixels.
    """

    image: np.ndarray = field(metadata={"json": False})
    valid: np.ndarray = field(metadata={"json": False})
    border_px: tuple[int, int, int, int]
    peak: float
    floor: float
    has_diffuse_floor: bool
    peak_xy: tuple[float, float]


def highlight_centre(image: np.ndarray, valid: Optional[np.ndarray] = None, level: float = 0.5) -> tuple[float, float]:
    """Intensity-weighted centre (x, y) of the pixels above ``level`` of the way from floor to peak."""
    img = np.asarray(image, dtype=np.float64)
    ok = np.isfinite(img) if valid is None else (np.asarray(valid, bool) & np.isfinite(img))
    if not ok.any():
        raise UrushiInputError("the image has no valid pixels")
    floor = float(np.median(img[ok]))
    peak = float(np.max(img[ok]))
    w = np.where(ok & (img >= floor + level * (peak - floor)), img - floor, 0.0)
    if w.sum() <= 0:
        raise UrushiInputError("no highlight found (the image is flat); check the photo and its exposure")
    ys, xs = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    return float((w * xs).sum() / w.sum()), float((w * ys).sum() / w.sum())


def prepare(photo: np.ndarray, valid: Optional[np.ndarray] = None, *, threshold: float = 0.1,
            margin_px: int = 4, min_side_px: int = 24, floor_threshold: float = 1e-3,
            border_px: Optional[Sequence[int]] = None) -> Measurement:
    """Locate the highlight in a linear photo and crop the fit region around it.

    The region is the bounding box of the connected pixels around the maximum that are
    more than ``threshold`` of the way from the floor to the peak, grown by 3/4 of its size
    (at least ``margin_px``) on each side, and cut to a square (of at least ``min_side_px``)
    around the peak when the highlight is a line; or ``border_px`` if given.
    """
    lum = luminance(photo)
    ok = np.isfinite(lum) if valid is None else (np.asarray(valid, bool) & np.isfinite(lum))
    if not ok.any():
        raise UrushiInputError("the photo has no valid pixels (A = 0 everywhere?)")
    floor = float(np.median(lum[ok]))
    # Isolated bright pixels (hot pixels, Monte Carlo fireflies) must not be taken for the
    # highlight: limit each pixel to twice its brightest neighbour when locating it.
    ring = np.ones((3, 3), bool)
    ring[1, 1] = False
    neighbours = ndimage.maximum_filter(np.where(ok, lum, -np.inf), footprint=ring, mode="nearest")
    lum_loc = np.where(ok, np.minimum(lum, 2.0 * np.maximum(neighbours, 0.0)), -np.inf)
    peak = float(np.max(lum_loc))
    if not peak > floor:
        raise UrushiInputError("no highlight in the photo (its maximum equals its median); check the exposure")
    if border_px is None:
        # The bright blob that holds the peak (a diffuse gradient elsewhere must not widen it),
        # grown by 3/4 of its size on each side: from 10 % of a Beckmann peak (|tan φ| = 1.5 m)
        # to ~3.8 m, where the lobe is 1e-6 of its peak.
        labels, _ = ndimage.label(ok & (lum_loc > floor + threshold * (peak - floor)))
        iy, ix = np.unravel_index(np.argmax(lum_loc), lum.shape)
        blob = labels == labels[iy, ix]
        ys, xs = np.nonzero(blob)
        h, w = lum.shape
        gx = max(margin_px, int(math.ceil(0.75 * (np.ptp(xs) + 1))))
        gy = max(margin_px, int(math.ceil(0.75 * (np.ptp(ys) + 1))))
        x0, x1 = max(0, int(xs.min()) - gx), min(w, int(xs.max()) + 1 + gx)
        y0, y1 = max(0, int(ys.min()) - gy), min(h, int(ys.max()) + 1 + gy)
        # A highlight *line* (cylinder, groove) needs only a square piece of itself around the
        # peak: the profile runs across it, and a longer strip only costs render time.
        side = max(min(x1 - x0, y1 - y0), min_side_px)
        if y1 - y0 > side:
            y0 = int(np.clip(iy - side // 2, 0, h - side)); y1 = y0 + side
        if x1 - x0 > side:
            x0 = int(np.clip(ix - side // 2, 0, w - side)); x1 = x0 + side
        border = (x0, y0, x1, y1)
    else:
        border = tuple(int(b) for b in border_px)
    x0, y0, x1, y1 = border
    crop, crop_ok = lum[y0:y1, x0:x1], ok[y0:y1, x0:x1]
    crop_floor = float(np.median(crop[crop_ok])) if crop_ok.any() else floor
    cx, cy = highlight_centre(crop, crop_ok)
    return Measurement(image=crop, valid=crop_ok, border_px=border, peak=float(crop[crop_ok].max()),
                       floor=floor, has_diffuse_floor=bool(min(floor, crop_floor) > floor_threshold * peak),
                       peak_xy=(cx + x0, cy + y0))


@dataclass(frozen=True)
class ProfileSampler:
    """Where the fit compares photo and model: a line orthogonal to the highlight line (Fig. 19),
    averaged over a band along it, or every valid pixel of a mask."""

    kind: str
    mask: np.ndarray = field(metadata={"json": False})
    points: np.ndarray = field(metadata={"json": False})    # (band, n, 2) row/col sample points
    offsets_px: np.ndarray = field(metadata={"json": False})  # (n,) position along the profile
    direction: tuple[float, float] = (1.0, 0.0)               # profile direction (dx, dy)

    def __call__(self, image: np.ndarray) -> np.ndarray:
        img = np.asarray(image, dtype=np.float64)
        if self.kind == "mask":
            return img[self.mask]
        vals = ndimage.map_coordinates(img, self.points.reshape(-1, 2).T, order=1, mode="nearest")
        return vals.reshape(self.points.shape[:2]).mean(axis=0)

    def pixels_used(self) -> np.ndarray:
        """(H, W) bool: the pixels a call reads (the mask, or the bilinear neighbours of the line)."""
        if self.kind == "mask":
            return self.mask.copy()
        h, w = self.mask.shape
        used = np.zeros((h, w), bool)
        r0, c0 = np.floor(self.points.reshape(-1, 2)).astype(int).T
        for dr in (0, 1):
            for dc in (0, 1):
                used[np.clip(r0 + dr, 0, h - 1), np.clip(c0 + dc, 0, w - 1)] = True
        return used


def make_sampler(measurement: Measurement, kind: str = "line", band_px: int = 2) -> ProfileSampler:
    """Profile sampler for the measurement's crop.

    ``line``: through the highlight centre along the minor axis of the bright region's
    intensity-weighted second moments (orthogonal to the highlight line), one sample per
    pixel across the crop, averaged over ``2·band_px + 1`` parallel lines. ``mask``: all
    valid pixels of the crop.
    """
    if kind not in PROFILES:
        raise UrushiInputError(f"profile {kind!r}: use one of {', '.join(PROFILES)}")
    img, ok = measurement.image, measurement.valid
    if kind == "mask":
        return ProfileSampler("mask", ok.copy(), np.zeros((1, 0, 2)), np.zeros(0))
    floor = float(np.median(img[ok]))
    w = np.where(ok & (img > floor + 0.2 * (img[ok].max() - floor)), img - floor, 0.0)
    ys, xs = np.mgrid[0:img.shape[0], 0:img.shape[1]].astype(np.float64)
    cx, cy = (w * xs).sum() / w.sum(), (w * ys).sum() / w.sum()
    cov = np.cov(np.stack([xs.ravel() - cx, ys.ravel() - cy]), aweights=w.ravel() + 1e-300)
    evals, evecs = np.linalg.eigh(cov)
    d = evecs[:, 0]                                  # minor axis: across the highlight line
    along = evecs[:, 1]
    half = 0.5 * min(img.shape) - 1.0
    t = np.arange(-math.floor(half), math.floor(half) + 1, dtype=np.float64)
    bands = np.arange(-band_px, band_px + 1, dtype=np.float64)
    px = cx + t[None, :] * d[0] + bands[:, None] * along[0]
    py = cy + t[None, :] * d[1] + bands[:, None] * along[1]
    inside = (px >= 0) & (px <= img.shape[1] - 1) & (py >= 0) & (py <= img.shape[0] - 1)
    keep = inside.all(axis=0)
    pts = np.stack([py[:, keep], px[:, keep]], axis=-1)
    return ProfileSampler("line", ok.copy(), pts, t[keep], (float(d[0]), float(d[1])))


# --------------------------------------------------------------------------- the fit

@dataclass(frozen=True)
class Evaluation(ResultMixin):
    """One evaluation of the search: m, the residual RMS and its linear coefficients."""

    m: float
    rmse: float
    amplitude: float
    diffuse: float
    offset: float
    seconds: float


@dataclass(frozen=True)
class CurvedFit(ResultMixin):
    """Result of fitting m to a photo of a curved object (``fit-curved --json`` keys).

    Attributes
    ----------
    m, m_stderr
        Fitted Beckmann m and its standard error (from the curvature of the residual sum
        of squares in log m, amplitudes profiled out; pixel noise assumed independent).
    R, R_interval
        Laser roughness from the calibration (inverse of eq. 13) and its prediction interval.
    method, amplitude, background, profile
        How it was fitted.
    rmse, rmse_rel
        Residual RMS (photo units) and relative to the highlight amplitude.
    amplitude_fit, diffuse_fit, offset_fit
        The linear coefficients at the final m.
    renders, evaluations
        Cycles renders used; every search evaluation (m, error).
    misalignment_px
        Highlight centre of photo minus model (dx, dy) [px]; ``shift_applied`` if corrected.
    verify_rmse_rel
        Analytic method: RMS of (verification render − analytic model) over the amplitude
        (None when the verification render was skipped).
    seconds
        Wall time of the fit, renders included.
    seconds_verify
        Of ``seconds``, the analytic method's verification render (0 for ``render``).
    supersample
        Analytic: samples per pixel axis of the geometry the fit used (0 for ``render``).
    plan
        The simulation plan used (dict).
    warnings
        What the user should know.
    """

    m: float
    m_stderr: float
    R: Optional[float]
    R_interval: Optional[tuple[float, float]]
    method: str
    amplitude: str
    background: str
    profile: str
    rmse: float
    rmse_rel: float
    amplitude_fit: float
    diffuse_fit: float
    offset_fit: float
    renders: int
    evaluations: tuple[Evaluation, ...]
    misalignment_px: tuple[float, float]
    shift_applied: bool
    verify_rmse_rel: Optional[float]
    seconds: float
    plan: dict
    warnings: tuple[str, ...]
    seconds_verify: float = 0.0
    supersample: int = 0
    profile_offsets_px: np.ndarray = field(default_factory=lambda: np.zeros(0), metadata={"json": False})
    profile_photo: np.ndarray = field(default_factory=lambda: np.zeros(0), metadata={"json": False})
    profile_model: np.ndarray = field(default_factory=lambda: np.zeros(0), metadata={"json": False})
    residuals: np.ndarray = field(default_factory=lambda: np.zeros(0), metadata={"json": False})


@dataclass
class _Search:
    """The least-squares objective of one fit: y ≈ A S(m) + B L + C on the sampled profile."""

    y: np.ndarray
    lambert: Optional[np.ndarray]
    offset: bool
    fixed_amplitude: Optional[float]
    model: Callable[[float], np.ndarray]
    evaluations: list = field(default_factory=list)
    cache: dict = field(default_factory=dict)

    def solve(self, m: float) -> tuple[float, np.ndarray, np.ndarray]:
        key = float(m)
        if key in self.cache:
            return self.cache[key]
        started = time.perf_counter()
        s = self.model(m)
        cols = [] if self.fixed_amplitude is not None else [s]
        if self.lambert is not None:
            cols.append(self.lambert)
        if self.offset:
            cols.append(np.ones_like(self.y))
        # Amplitudes in closed form (variable projection, shared with the flat fit).
        fixed = None if self.fixed_amplitude is None else self.fixed_amplitude * s
        lin = varpro.solve_linear(self.y, cols, fixed=fixed)
        coef, resid, rss = lin.coef, self.y - lin.prediction, lin.rss
        full = coef if self.fixed_amplitude is None else np.concatenate([[self.fixed_amplitude], coef])
        names = ["A"] + (["B"] if self.lambert is not None else []) + (["C"] if self.offset else [])
        c = dict(zip(names, full))
        self.evaluations.append(Evaluation(m=key, rmse=math.sqrt(rss / resid.size), amplitude=float(c.get("A", 0.0)),
                                           diffuse=float(c.get("B", 0.0)), offset=float(c.get("C", 0.0)),
                                           seconds=time.perf_counter() - started))
        self.cache[key] = (rss, full, resid)
        return self.cache[key]

    @property
    def n_linear(self) -> int:
        return (self.fixed_amplitude is None) + (self.lambert is not None) + self.offset


def search_log_m(objective: Callable[[float], float], bounds: tuple[float, float], xatol: float = 2e-3,
                 progress: Optional[ProgressCallback] = None, expected_steps: int = 20) -> float:
    """Minimize ``objective(m)`` over ``bounds`` on u = ln m, reporting each evaluation.

    The search is the flat fit's (:func:`urushi.core.fit.varpro.minimize_log`: bounded
    Brent, golden section with parabolic steps); ``xatol`` is the tolerance on ln m
    (2e-3 = 0.2 % of m).
    """
    count = [0]

    def f(m: float) -> float:
        count[0] += 1
        report(progress, min(0.95, count[0] / expected_steps), f"evaluation {count[0]}: m = {m:.5g}")
        return objective(m)

    return varpro.minimize_log(f, bounds[0], bounds[1], xatol)


def _stderr_from_curvature(points: list[tuple[float, float]], m_hat: float, rss_min: float, dof: int) -> float:
    """σ_m from a parabola fitted to (ln m, RSS) near the minimum: σ_u² = 2 s² / RSS''(u)."""
    u_hat = math.log(m_hat)
    pts = sorted(points, key=lambda p: abs(math.log(p[0]) - u_hat))[:5]
    if len(pts) < 3 or dof <= 0:
        return float("nan")
    u = np.array([math.log(p[0]) for p in pts]) - u_hat
    r = np.array([p[1] for p in pts])
    if np.ptp(u) <= 0:
        return float("nan")
    curv = 2.0 * np.polyfit(u, r, 2)[0]
    if not curv > 0:
        return float("nan")
    s2 = rss_min / dof
    return float(m_hat * math.sqrt(2.0 * s2 / curv))


def fit_profile(measurement: Measurement, model: Callable[[float], np.ndarray], *,
                lambert: Optional[np.ndarray] = None, amplitude: str = "free", background: str = "auto",
                profile: str = "line", white: Optional[float] = None, bounds: tuple[float, float] = M_BOUNDS,
                xatol: float = 2e-3, register: bool = False, curvature_step: Optional[float] = 0.03,
                progress: Optional[ProgressCallback] = None) -> dict:
    """Fit m: search ln m with the linear coefficients in closed form (see module docstring).

    Parameters
    ----------
    measurement
        From :func:`prepare`.
    model
        ``model(m)`` → (H, W) predicted specular image on the measurement's crop (photo
        pixels, light of 1 W/sr): numpy (analytic) or a render (render method).
    lambert
        (H, W) white-Lambertian image of the same crop (diffuse term), or None.
    amplitude
        ``free`` or ``absolute`` (photo normalized by a white reference; needs ``white``).
    background
        ``diffuse`` (fit B·L, needs ``lambert``), ``offset`` (fit C), ``none``, or ``auto``
        (``diffuse`` if the photo has a diffuse floor and ``lambert`` is given, else
        ``offset`` if it has a floor, else ``none``).
    profile
        ``line`` (orthogonal to the highlight line, Fig. 19) or ``mask`` (every pixel).
    register
        Shift the photo onto the model's highlight position before fitting (the
        misalignment is measured and reported either way).
    curvature_step
        Step in ln m for the σ estimate from extra evaluations (analytic: cheap); None uses
        the search's own evaluations (render method).

    Returns
    -------
    dict
        ``m``, ``m_stderr``, ``rmse``, ``rmse_rel``, coefficients, evaluations, misalignment,
        profiles and warnings (assembled into :class:`CurvedFit` by the caller).
    """
    if amplitude not in AMPLITUDES:
        raise UrushiInputError(f"amplitude {amplitude!r}: use one of {', '.join(AMPLITUDES)}")
    if background not in BACKGROUNDS:
        raise UrushiInputError(f"background {background!r}: use one of {', '.join(BACKGROUNDS)}")
    warnings: list[str] = []
    if background == "auto":
        background = ("diffuse" if lambert is not None else "offset") if measurement.has_diffuse_floor else "none"
    if background == "diffuse" and lambert is None:
        raise UrushiInputError("background 'diffuse' needs the Lambertian image of the scene; use 'offset'")
    if amplitude == "absolute" and not (white and white > 0):
        raise UrushiInputError("absolute amplitude needs the white reference value (photo normalized by a white standard)")

    def run(shift_xy: Optional[tuple[float, float]]):
        image, valid = measurement.image, measurement.valid
        if shift_xy is not None:
            back = (-shift_xy[1], -shift_xy[0])
            image = ndimage.shift(np.where(valid, image, 0.0), back, order=1, mode="nearest")
            valid = ndimage.shift(valid.astype(float), back, order=0, mode="constant") > 0.5
        meas = dataclasses.replace(measurement, image=image, valid=valid)
        sampler = make_sampler(meas, profile)
        if sampler.kind == "line":
            # Invalid (clipped) pixels must not enter the line.
            ok_line = ndimage.map_coordinates(valid.astype(float), sampler.points.reshape(-1, 2).T, order=0)
            if ok_line.min() < 0.5:
                warnings.append("the profile line crosses invalid (clipped) pixels; fitting every valid pixel instead")
                sampler = make_sampler(meas, "mask")
        # A SpecularModel evaluates only the pixels the profile reads (the line's few dozen).
        local = model.restrict(sampler.pixels_used()) if isinstance(model, SpecularModel) else model
        search = _Search(y=sampler(image), lambert=None if background != "diffuse" else sampler(lambert),
                         offset=background == "offset", fixed_amplitude=None if amplitude == "free" else 1.0 / white,
                         model=lambda m: sampler(local(m)))
        return sampler, search, search_log_m(lambda m: search.solve(m)[0], bounds, xatol, progress)

    sampler, search, m_hat = run(None)
    # Misalignment: highlight centres of photo and model at the fitted m.
    px, py = highlight_centre(measurement.image, measurement.valid)
    mx, my = highlight_centre(model(m_hat))
    offset_xy = (px - mx, py - my)
    shifted = bool(register and math.hypot(*offset_xy) > 0.05)
    if shifted:
        first = search.evaluations
        sampler, search, m_hat = run(offset_xy)
        search.evaluations[:0] = first
    elif math.hypot(*offset_xy) > 1.0:
        warnings.append(f"photo and model highlights are {math.hypot(*offset_xy):.1f} px apart "
                        f"(dx {offset_xy[0]:+.1f}, dy {offset_xy[1]:+.1f}); check the capture geometry or "
                        "use --register to shift the photo")
    y = search.y
    rss, coef, resid = search.solve(m_hat)
    if m_hat <= bounds[0] * 1.01 or m_hat >= bounds[1] / 1.01:
        warnings.append(f"m = {m_hat:.4g} is at the edge of the search interval {bounds}; widen --m-min/--m-max")
    dof = y.size - search.n_linear - 1
    if curvature_step:
        points = [(m_hat * math.exp(k * curvature_step), search.solve(m_hat * math.exp(k * curvature_step))[0])
                  for k in (-1, 1)] + [(m_hat, rss)]
    else:
        points = [(e.m, e.rmse ** 2 * y.size) for e in search.evaluations]
    m_stderr = _stderr_from_curvature(points, m_hat, rss, dof)
    amp = float(np.max(np.abs(coef[0] * search.model(m_hat)))) or 1.0
    rmse = math.sqrt(rss / y.size)
    return {"m": m_hat, "m_stderr": m_stderr, "rmse": rmse, "rmse_rel": rmse / amp, "coef": coef,
            "background": background, "evaluations": tuple(search.evaluations),
            "misalignment_px": offset_xy, "shift_applied": shifted, "profile_kind": sampler.kind,
            "offsets": sampler.offsets_px if sampler.kind == "line" else np.arange(y.size, dtype=float),
            "profile_photo": y, "profile_model": y - resid, "residuals": resid, "warnings": warnings,
            "amplitude_peak": amp}


def verify(render_image: np.ndarray, model_image: np.ndarray) -> float:
    """RMS of (render − analytic model) at the final m relative to the model's peak."""
    peak = float(np.max(np.abs(model_image))) or 1.0
    return float(np.sqrt(np.mean((np.asarray(render_image) - np.asarray(model_image)) ** 2)) / peak)


def calibration_R(m: float, calibration=None) -> tuple[Optional[float], Optional[tuple[float, float]], list[str]]:
    """R from m via the calibration (default: the paper's, eq. 13) with its prediction interval."""
    from ..calibration import regression

    cal = calibration if calibration is not None else regression.PAPER
    pred = cal.predict_R(m)
    return float(pred.R), (tuple(float(v) for v in pred.interval) if pred.interval else None), list(pred.warnings)


def make_result(fit: dict, *, method: str, amplitude: str, renders: int, seconds: float, plan: dict,
                verify_rmse_rel: Optional[float] = None, calibration=None, warnings: Sequence[str] = (),
                seconds_verify: float = 0.0, supersample: int = 0) -> CurvedFit:
    """Assemble :class:`CurvedFit` from :func:`fit_profile`'s output."""
    R, interval, cal_warn = calibration_R(fit["m"], calibration)
    coef = list(fit["coef"])
    names = ["A"] + (["B"] if fit["background"] == "diffuse" else []) + (["C"] if fit["background"] == "offset" else [])
    c = dict(zip(names, coef))
    return CurvedFit(
        m=fit["m"], m_stderr=fit["m_stderr"], R=R, R_interval=interval, method=method, amplitude=amplitude,
        background=fit["background"], profile=fit["profile_kind"], rmse=fit["rmse"], rmse_rel=fit["rmse_rel"],
        amplitude_fit=float(c.get("A", 0.0)), diffuse_fit=float(c.get("B", 0.0)), offset_fit=float(c.get("C", 0.0)),
        renders=int(renders), evaluations=fit["evaluations"], misalignment_px=tuple(fit["misalignment_px"]),
        shift_applied=fit["shift_applied"], verify_rmse_rel=verify_rmse_rel, seconds=float(seconds), plan=dict(plan),
        warnings=tuple(list(fit["warnings"]) + list(warnings) + cal_warn), seconds_verify=float(seconds_verify),
        supersample=int(supersample),
        profile_offsets_px=np.asarray(fit["offsets"]), profile_photo=np.asarray(fit["profile_photo"]),
        profile_model=np.asarray(fit["profile_model"]), residuals=np.asarray(fit["residuals"]))


def plot_profiles(result: CurvedFit, path, title: str = "") -> None:
    """Captured vs fitted profile (and residuals) as a PNG, written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..util.atomic import atomic_path

    fig, (ax, axr) = plt.subplots(2, 1, figsize=(6.4, 5.2), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    x = result.profile_offsets_px
    ax.plot(x, result.profile_photo, "k.", ms=4, label="photo")
    ax.plot(x, result.profile_model, "r-", lw=1.5,
            label=f"fit ({result.method}): m = {result.m:.4g} ± {result.m_stderr:.2g}")
    ax.set_ylabel("luminance (photo units)")
    ax.legend(loc="upper right", fontsize=8)
    xlabel = ("position across the highlight line [px]" if result.profile == "line" else "pixel index in the mask")
    ax.set_title(title or f"Curved-object fit, {result.profile} profile")
    axr.plot(x, result.residuals, "b.", ms=3)
    axr.axhline(0.0, color="0.5", lw=0.8)
    axr.set_xlabel(xlabel)
    axr.set_ylabel("residual")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
