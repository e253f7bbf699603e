"""Specular peak finding and intensity profiles of a flat-sample highlight (paper §4.2).

Pixel coordinates follow :mod:`core.capture.geometry`: ``x`` = column, ``y`` = row, pixel centres at
integers, row 0 at the top.

The paper fits a 1-D profile of the highlight, relying on the isotropy of the 2-D intensity
distribution (Fig. 11). :func:`radial_profile` averages every valid pixel by its distance
from the peak, keeping per-bin counts, scatter and weights so that a fit to the profile is
a weighted least-squares fit to the pixels; :func:`line_profiles` gives the x and y cuts
through the peak, as in the paper's figures.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike
from scipy import ndimage

from ..util.errors import UrushiInputError
from ..util.results import ResultMixin

_MAD_TO_SIGMA = 1.482602218505602  # 1/Φ⁻¹(3/4): MAD of a normal sample → σ


@dataclasses.dataclass(frozen=True)
class Peak(ResultMixin):
    """A located specular peak.

    Attributes
    ----------
    x, y
        Sub-pixel position (column, row) in pixels.
    amplitude
        Peak height above the floor, in image units (from the lightly smoothed image).
    floor
        Robust estimate of the diffuse floor (median of the valid pixels).
    noise
        Robust per-pixel noise σ (scaled MAD of neighbour differences).
    hwhm_px
        Half width at half maximum of the observed lobe in pixels, from the area above
        half maximum of the unsmoothed image (``√(area/π)``); includes any blur by the
        light and the pixels.
    snr
        ``amplitude / noise``.
    source
        ``"auto"`` or ``"manual"``.
    """

    x: float
    y: float
    amplitude: float
    floor: float
    noise: float
    hwhm_px: float
    snr: float
    source: str


@dataclasses.dataclass(frozen=True)
class RadialProfile(ResultMixin):
    """Intensity against distance from the peak, binned (arrays, one entry per non-empty bin).

    Attributes
    ----------
    r_px
        Mean distance of the bin's pixels from the peak (px).
    r2_mean
        Mean squared distance (px²); the model is evaluated at ``√r2_mean`` because the
        lobe depends on φ through tan²φ ∝ r² to first order.
    mean
        Weighted mean intensity of the bin.
    count
        Number of valid pixels.
    variance
        Scatter (sample variance, ddof = 1) of the pixels in the bin; NaN for one pixel.
    weight
        Sum of the pixel weights (1/variance from the HDR merge, or 1 per pixel).
    sem
        Standard error of ``mean``: ``√(1/weight)`` with HDR variances, otherwise
        ``√(variance/count)``.
    bin_px
        Bin width (px).
    center
        The peak position used (x, y).
    """

    r_px: np.ndarray = dataclasses.field(metadata={"json": False})
    r2_mean: np.ndarray = dataclasses.field(metadata={"json": False})
    mean: np.ndarray = dataclasses.field(metadata={"json": False})
    count: np.ndarray = dataclasses.field(metadata={"json": False})
    variance: np.ndarray = dataclasses.field(metadata={"json": False})
    weight: np.ndarray = dataclasses.field(metadata={"json": False})
    sem: np.ndarray = dataclasses.field(metadata={"json": False})
    bin_px: float = 0.25
    center: Tuple[float, float] = (0.0, 0.0)


@dataclasses.dataclass(frozen=True)
class LineProfile(ResultMixin):
    """Cut through the peak along x (a row) or y (a column), bilinearly interpolated.

    ``offset_px`` is the signed distance from the peak (+x right, +y down the rows);
    ``valid`` is False where an interpolation neighbour is invalid or outside the image.
    """

    axis: str
    offset_px: np.ndarray = dataclasses.field(metadata={"json": False})
    values: np.ndarray = dataclasses.field(metadata={"json": False})
    valid: np.ndarray = dataclasses.field(metadata={"json": False})


def _robust_floor_noise(img: np.ndarray, ok: np.ndarray) -> Tuple[float, float]:
    """Floor = median of the valid pixels; noise σ from the MAD of horizontal neighbour
    differences (/√2), which smooth structure such as a wide lobe does not inflate."""
    values = img[ok]
    if values.size > 40_000:  # a regular subsample of ~20k pixels pins the median to ~1 % of σ
        values = values[:: values.size // 20_000]
    floor = float(np.median(values))
    pair = ok[:, 1:] & ok[:, :-1]
    diff = img[:, 1:][pair] - img[:, :-1][pair]  # only valid pairs: an inf at an invalid pixel gives no inf − inf
    if diff.size > 40_000:
        diff = diff[:: diff.size // 20_000]
    noise = _MAD_TO_SIGMA * float(np.median(np.abs(diff - np.median(diff)))) / math.sqrt(2.0) if diff.size else 0.0
    return floor, noise


def _box3(img: np.ndarray, i: int, j: int) -> float:
    """Mean of the 3 × 3 neighbourhood of (i, j), clipped at the border."""
    return float(img[max(j - 1, 0):j + 2, max(i - 1, 0):i + 2].mean())


def _coarse_maximum(img: np.ndarray, denoise: bool, candidates: int = 64) -> Tuple[int, int]:
    """(row, column) of the brightest 3 × 3 median among the brightest pixels.

    A 3 × 3 median ignores isolated hot pixels however bright; evaluating it only at the
    ``candidates`` brightest pixels costs ~1 ms on 512² instead of filtering the image.
    A flat clipped core gives many equal candidates; any of them is a fine start for the
    centroid that follows.
    """
    flat = img.ravel()
    # Threshold from a 1/16 subsample, then the pixels above it: ~20× faster than an
    # argpartition of the whole image (which degrades on the ties of a dark background).
    sub = flat[::16]
    q = min(max(candidates // 16, 1), sub.size)
    idx = np.flatnonzero(flat >= np.partition(sub, sub.size - q)[sub.size - q])
    if idx.size > candidates:
        idx = idx[np.argpartition(flat[idx], idx.size - candidates)[idx.size - candidates:]]
    if not denoise:
        best = int(idx[np.argmax(flat[idx])])
    else:
        jj, ii = np.unravel_index(idx, img.shape)
        med = [float(np.median(img[max(j - 1, 0):j + 2, max(i - 1, 0):i + 2])) for i, j in zip(ii, jj)]
        best = int(idx[int(np.argmax(med))])
    j0, i0 = np.unravel_index(best, img.shape)
    return int(j0), int(i0)


def _half_max_area(img: np.ndarray, i0: int, j0: int, level: float) -> int:
    """Pixels of the connected region above ``level`` that contains (i0, j0).

    Labelled in a window around the peak that doubles until the region does not touch it,
    so a small highlight in a large image costs a small window.
    """
    h, w = img.shape
    half = 16
    while True:
        ja, jb, ia, ib = max(j0 - half, 0), min(j0 + half + 1, h), max(i0 - half, 0), min(i0 + half + 1, w)
        above = img[ja:jb, ia:ib] > level
        if not above[j0 - ja, i0 - ia]:
            return 1
        labels, _ = ndimage.label(above)
        region = labels == labels[j0 - ja, i0 - ia]
        whole = (ja, jb, ia, ib) == (0, h, 0, w)
        touches = (region[0].any() and ja > 0) or (region[-1].any() and jb < h) or \
                  (region[:, 0].any() and ia > 0) or (region[:, -1].any() and ib < w)
        if whole or not touches:
            return int(np.count_nonzero(region))
        half *= 2


def find_peak(image: ArrayLike, valid: Optional[ArrayLike] = None,
              peak: Optional[Tuple[float, float]] = None, denoise: bool = True,
              iterations: int = 30) -> Peak:
    """Locate the specular peak to sub-pixel accuracy.

    1. Diffuse floor from the median of the valid pixels, noise from the MAD of
       neighbour differences.
    2. Coarse maximum: the brightest 3 × 3 median among the brightest pixels (robust to
       isolated hot pixels).
    3. HWHM from the area of the connected region above half maximum (unsmoothed).
    4. Sub-pixel position: iterated centroid of ``max(I − floor, 0)`` under a Gaussian
       window of width HWHM centred on the current estimate. For a symmetric lobe the
       window's centre converges to the lobe's centre (a fixed point of the iteration),
       so the estimate is unbiased by the window; noise only adds scatter.

    Parameters
    ----------
    image
        2-D intensity (H, W).
    valid
        Boolean mask; invalid pixels (A = 0, clipped: their value is a lower bound) still
        count for locating the peak but not for the floor.
    peak
        Manual override ``(x, y)``; the amplitude, floor and width are still measured there.
    denoise
        Smooth (3 × 3 box) before taking the coarse maximum and the width.
    iterations
        Maximum number of centroid iterations (stops earlier below 1e-6 px change).

    Returns
    -------
    Peak
    """
    img = np.asarray(image, dtype=np.float64)
    if img.ndim != 2:
        raise UrushiInputError(f"image has shape {img.shape}; expected a 2-D intensity array")
    ok = np.isfinite(img) if valid is None else (np.asarray(valid, dtype=bool) & np.isfinite(img))
    if not ok.any():
        raise UrushiInputError("image has no valid pixels; check the alpha channel (A = 0 marks invalid)")
    floor, noise = _robust_floor_noise(img, ok)
    filled = np.where(np.isfinite(img), img, floor)
    h, w = img.shape
    if peak is None:
        j0, i0 = _coarse_maximum(filled, denoise)
        source = "auto"
    else:
        i0, j0 = int(round(peak[0])), int(round(peak[1]))
        if not (0 <= i0 < w and 0 <= j0 < h):
            raise UrushiInputError(f"manual peak ({peak[0]}, {peak[1]}) lies outside the {w} x {h} image; "
                                   "give x (column) and y (row) in pixels")
        source = "manual"
    amplitude = float(_box3(filled, i0, j0) - floor) if denoise else float(filled[j0, i0] - floor)
    # Width from the unsmoothed image (smoothing would make a sub-pixel lobe look 3 px wide).
    area = _half_max_area(filled, i0, j0, floor + 0.5 * float(filled[j0, i0] - floor))
    hwhm = math.sqrt(max(area, 0.2) / math.pi)
    snr = amplitude / noise if noise > 0 else math.inf
    if peak is not None:
        return Peak(float(peak[0]), float(peak[1]), amplitude, floor, noise, hwhm, snr, source)

    excess = np.maximum(filled - floor, 0.0)
    # The centroid only needs a neighbourhood of a few widths around the peak.
    half = int(math.ceil(3 * max(hwhm, 1.0))) + 2
    ja, jb, ia, ib = max(j0 - half, 0), min(j0 + half + 1, h), max(i0 - half, 0), min(i0 + half + 1, w)
    sub = excess[ja:jb, ia:ib]
    yy = np.arange(ja, jb, dtype=np.float64)[:, None]
    xx = np.arange(ia, ib, dtype=np.float64)[None, :]
    s2 = 2.0 * max(hwhm, 0.75) ** 2
    x, y = float(i0), float(j0)
    for _ in range(iterations):
        wgt = sub * np.exp(-((xx - x) ** 2 + (yy - y) ** 2) / s2)
        total = wgt.sum()
        if not total > 0:
            break
        nx, ny = float((wgt * xx).sum() / total), float((wgt * yy).sum() / total)
        done = abs(nx - x) < 1e-6 and abs(ny - y) < 1e-6
        x, y = nx, ny
        if done:
            break
    return Peak(x, y, amplitude, floor, noise, hwhm, snr, source)


def radial_profile(image: ArrayLike, center: Tuple[float, float], valid: Optional[ArrayLike] = None,
                   variance: Optional[ArrayLike] = None, r_max: Optional[float] = None,
                   bin_px: float = 0.25) -> RadialProfile:
    """Bin valid pixels by their distance from ``center`` (x, y).

    Parameters
    ----------
    image
        2-D intensity.
    center
        Peak position (x, y) in pixels.
    valid
        Pixels to use (A = 1); non-finite pixels are always dropped.
    variance
        Per-pixel variance from the HDR merge; pixels are weighted by 1/variance and
        pixels with variance ≤ 0 or non-finite are dropped. ``None``: weight 1 each.
    r_max
        Largest distance (px) to include; default the whole image.
    bin_px
        Bin width in pixels.

    Returns
    -------
    RadialProfile
        Only bins with at least one pixel.
    """
    img = np.asarray(image, dtype=np.float64)
    ok = np.isfinite(img)
    if valid is not None:
        ok &= np.asarray(valid, dtype=bool)
    cx, cy = float(center[0]), float(center[1])
    h, w = img.shape
    # Work on the bounding box of the disc only: a small lobe in a large image stays cheap.
    if r_max is not None:
        ja, jb = max(int(math.floor(cy - r_max)), 0), min(int(math.ceil(cy + r_max)) + 1, h)
        ia, ib = max(int(math.floor(cx - r_max)), 0), min(int(math.ceil(cx + r_max)) + 1, w)
    else:
        ja, jb, ia, ib = 0, h, 0, w
    img, ok = img[ja:jb, ia:ib], ok[ja:jb, ia:ib]
    dy2 = (np.arange(ja, jb, dtype=np.float64) - cy) ** 2
    dx2 = (np.arange(ia, ib, dtype=np.float64) - cx) ** 2
    r2 = dy2[:, None] + dx2[None, :]
    if r_max is not None:
        ok &= r2 <= r_max * r_max
    if variance is not None:
        var = np.asarray(variance, dtype=np.float64)[ja:jb, ia:ib]
        ok &= np.isfinite(var) & (var > 0)
        wgt = np.where(ok, 1.0 / np.where(ok, var, 1.0), 0.0)[ok]
    else:
        wgt = np.ones(int(ok.sum()))
    vals, r2 = img[ok], r2[ok]
    r = np.sqrt(r2)
    idx = (r / bin_px).astype(np.int64)
    n = int(idx.max()) + 1 if idx.size else 0
    count = np.bincount(idx, minlength=n).astype(np.float64)
    wsum = np.bincount(idx, wgt, n)
    keep = count > 0
    mean = np.bincount(idx, wgt * vals, n)[keep] / wsum[keep]
    r_mean = np.bincount(idx, r, n)[keep] / count[keep]
    r2_mean = np.bincount(idx, r2, n)[keep] / count[keep]
    plain_mean = np.bincount(idx, vals, n)[keep] / count[keep]
    sq = np.bincount(idx, vals * vals, n)[keep]
    cnt = count[keep]
    with np.errstate(invalid="ignore", divide="ignore"):
        scatter = np.where(cnt > 1, (sq - cnt * plain_mean**2) / (cnt - 1), np.nan)
        scatter = np.maximum(scatter, 0.0)
        sem = np.sqrt(1.0 / wsum[keep]) if variance is not None else np.sqrt(scatter / cnt)
    return RadialProfile(r_mean, r2_mean, mean, cnt.astype(np.int64), scatter, wsum[keep], sem,
                         float(bin_px), (cx, cy))


def line_profiles(image: ArrayLike, center: Tuple[float, float], valid: Optional[ArrayLike] = None,
                  half_length: Optional[int] = None) -> Tuple[LineProfile, LineProfile]:
    """The x cut (along the row through the peak) and the y cut (along the column).

    Samples at integer offsets from the sub-pixel peak, bilinearly interpolated so that
    offset 0 is the peak itself.
    """
    img = np.asarray(image, dtype=np.float64)
    h, w = img.shape
    ok = np.isfinite(img) if valid is None else (np.asarray(valid, dtype=bool) & np.isfinite(img))
    cx, cy = float(center[0]), float(center[1])
    n = half_length if half_length is not None else max(w, h)
    offs = np.arange(-n, n + 1, dtype=np.float64)
    out = []
    for axis, xs, ys in (("x", cx + offs, np.full_like(offs, cy)), ("y", np.full_like(offs, cx), cy + offs)):
        inside = (xs >= 0) & (xs <= w - 1) & (ys >= 0) & (ys <= h - 1)
        xs_c, ys_c = np.clip(xs, 0, w - 1), np.clip(ys, 0, h - 1)
        vals = ndimage.map_coordinates(np.where(ok, img, 0.0), [ys_c, xs_c], order=1, mode="nearest")
        # A sample is valid only if every bilinear neighbour is.
        x0, y0 = np.floor(xs_c).astype(int), np.floor(ys_c).astype(int)
        x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
        good = inside & ok[y0, x0] & ok[y0, x1] & ok[y1, x0] & ok[y1, x1]
        out.append(LineProfile(axis, offs[inside], vals[inside], good[inside]))
    return out[0], out[1]
