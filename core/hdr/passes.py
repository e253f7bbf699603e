"""The merge's passes over the frames, chunk by chunk (``merge`` decides which pass runs when).

A frame's float32 ``y`` (DN above black, ``readers.RawFrame``, in its site layout) is cut into chunks
of about :data:`CHUNK_SAMPLES` samples along its first axis. Per chunk, one pass finds the photosites
below their clip point, adds the exposure-ratio sums of the pair with the previous frame (``pairs``)
and adds the frame to the estimator's sums (``estimators``), while the chunk is in the cache. Masks
are applied by multiplying with them, not with ``where=`` (numpy's masked loops are ~30× slower on
masks that change from photosite to photosite, as noise makes them near a clip point). The last pass turns the
sums into radiance, the lower bound where clipped, and RGB (one pixel per Bayer quad, or per pixel
of a linear DNG), again chunk by chunk, straight into the float32 output.

Chunking changes no value: every step is per photosite, and the ratio sums add integer DN values,
exact in float64 in any order.
"""

from __future__ import annotations

from typing import Iterator

import numpy as np

from .estimators import Accumulator, NoiseModel
from .pairs import PairBounds, RatioSums, add_ratio_sums, noise_rows
from .readers import FrameHeader, RawFrame, site_row

#: Samples per chunk: float32 temporaries of 1 MiB, which stay in a core's L2 cache.
CHUNK_SAMPLES = 1 << 18


def chunks(shape: tuple[int, ...]) -> Iterator[slice]:
    """Slices of the first axis of an array of ``shape``, each about :data:`CHUNK_SAMPLES` samples."""
    per_row = int(np.prod(shape[1:]))
    step = max(1, CHUNK_SAMPLES // max(per_row, 1))
    for start in range(0, shape[0], step):
        yield slice(start, min(start + step, shape[0]))


def frame_pass(acc: Accumulator, frame: RawFrame, index: int, clip: np.ndarray, *, accumulate: bool,
               pair: tuple[RawFrame, np.ndarray, float] | None = None,
               noise: NoiseModel | None = None) -> tuple[RatioSums | None, int]:
    """One pass over ``frame`` (number ``index`` of the bracket, clip points ``clip`` per plane, DN).

    With ``pair = (previous frame, its clips, nominal ratio)`` the exposure-ratio sums of the pair are
    returned; with ``accumulate`` the frame is added to ``acc`` (``noise`` for the weights) and the
    number of its photosites below clip is returned (else 0).
    """
    clip32, clip64 = frame.per_site(clip, np.float32), frame.per_site(clip)
    sums = None
    if pair is not None:
        previous, previous_clip, nominal = pair
        bounds = PairBounds.of(previous.per_site(previous_clip), clip64)
        sums = RatioSums()
    below = 0
    for rows in chunks(frame.y.shape):
        y = frame.y[rows]
        unsat = y < clip32  # the estimators compare with the float32 clip (as they always have)
        if pair is not None:
            add_ratio_sums(sums, previous.y[rows], y, bounds, nominal)
        if accumulate:
            acc.add(rows, y, unsat, index, clip64, noise)
            below += int(np.count_nonzero(unsat))
    return sums, below


def plane_shape(frame: RawFrame) -> tuple[int, int, int]:
    """(planes, rows, columns) of one plane stack: (4, H/2, W/2) for a mosaic, (3, H, W) linear."""
    planes = frame.planes()
    return (int(np.prod(planes.shape[:-2])), *planes.shape[-2:])


def pair_noise(previous: RawFrame, previous_clip: np.ndarray, frame: RawFrame, clip: np.ndarray,
               nominal: float, rho: float) -> tuple[np.ndarray, np.ndarray]:
    """The noise rows of one pair (``pairs.noise_rows``) from the plane rows it samples."""
    shape = plane_shape(frame)

    def rows_of(f: RawFrame):
        # Whole rows of ``y`` first (contiguous copies), then the planes of those few rows.
        if f.header.layout == "cfa":
            return lambda idx: f.y[idx].transpose(1, 3, 0, 2).reshape(shape[0], len(idx), shape[2])
        return lambda idx: f.y[idx].transpose(2, 0, 1)

    bounds = PairBounds.of(np.asarray(previous_clip, np.float64).reshape(-1, 1, 1),
                           np.asarray(clip, np.float64).reshape(-1, 1, 1))
    return noise_rows(rows_of(previous), rows_of(frame), shape, bounds, nominal, rho)


def finish(acc: Accumulator, header: FrameHeader, noise: NoiseModel | None,
           bound: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """(h, w, 3) float32 RGB, (h, w) valid, (h, w, 3) float32 variance, and the most frames a
    photosite used. Radiance and variance are divided by ``scale`` (and its square); where a
    photosite is clipped in every frame its radiance is ``bound`` (per plane), the lower bound."""
    shape = acc.shape
    out_cols = shape[2] if header.layout == "cfa" else shape[1]
    rgb = np.empty((shape[0], out_cols, 3), np.float32)
    variance = np.empty_like(rgb)
    valid = np.empty((shape[0], out_cols), bool)
    bound = site_row(bound, header.layout, shape)
    most = 0
    for rows in chunks(shape):
        radiance, used, var, count = acc.result(rows, noise)
        if scale != 1.0:
            radiance /= scale
            var /= scale * scale
        radiance += bound * ~used  # radiance is 0 where a photosite was never used: the bound, exactly
        _to_rgb(header, radiance, used, var, rgb[rows], valid[rows], variance[rows])
        most = max(most, int(count.max()))
    return rgb, valid, variance, most


def _to_rgb(header: FrameHeader, radiance: np.ndarray, used: np.ndarray, variance: np.ndarray,
            rgb: np.ndarray, valid: np.ndarray, rgb_variance: np.ndarray) -> None:
    """A chunk in the site layout into the output chunk: a mosaic's quad gives R, the mean of its
    greens and B (variance: R, a quarter of the greens' sum, B); valid where no plane was clipped."""
    if header.layout == "linear":
        rgb[...], rgb_variance[...] = radiance, variance
        np.logical_and(np.logical_and(used[..., 0], used[..., 1]), used[..., 2], out=valid)
        return
    sites = [divmod(k, 2) for k in range(4)]
    red, blue = sites[header.pattern.index("R")], sites[header.pattern.index("B")]
    g1, g2 = (sites[k] for k, c in enumerate(header.pattern) if c == "G")

    def at(a: np.ndarray, site: tuple[int, int]) -> np.ndarray:
        return a[:, site[0], :, site[1]]

    for out, a, half in ((rgb, radiance, 0.5), (rgb_variance, variance, 0.25)):
        out[..., 0], out[..., 2] = at(a, red), at(a, blue)
        out[..., 1] = half * (at(a, g1) + at(a, g2))
    np.logical_and(np.logical_and(used[:, 0, :, 0], used[:, 0, :, 1]),
                   np.logical_and(used[:, 1, :, 0], used[:, 1, :, 1]), out=valid)
