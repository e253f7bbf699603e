"""The photo reduced to what the curved fit uses: luminance, the fit region and the profile."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np
from scipy import ndimage

from ...util.errors import UrushiInputError
from ...util.results import ResultMixin

#: Rec.709 luminance weights: the fit works on luminance (the specular term is white).
LUMA = np.array([0.2126, 0.7152, 0.0722])
PROFILES = ("line", "mask")


def luminance(image: np.ndarray) -> np.ndarray:
    """(H, W) luminance of an (H, W), (H, W, 3) or (H, W, 4) linear image (alpha ignored)."""
    img = np.asarray(image, dtype=np.float64)
    if img.ndim == 2:
        return img
    if img.ndim == 3 and img.shape[2] >= 3:
        return img[..., :3] @ LUMA
    raise UrushiInputError(f"image of shape {img.shape}: need (H, W) or (H, W, 3/4)")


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
