"""Normalisation by a matte white reference standard (paper §4.2: "relative value, normalized using
a white reference standard with a matte surface photographed under the same conditions").

The white bracket is merged like the object's; its robust mean per channel over a region (default:
the central 50 % of width and height) is the factor each channel of the object's image is divided
by, so that 1.0 means "as bright as the white standard". The robust mean drops values more than
3 robust standard deviations (1.4826 · MAD) from the median, then averages.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..util.errors import UrushiInputError

DEFAULT_FRACTION = 0.5
OUTLIER_SIGMAS = 3.0


def region_box(shape: tuple[int, int], region: float | Sequence[int] | None) -> tuple[int, int, int, int]:
    """``(x0, y0, x1, y1)`` half-open pixel box of ``region`` in an image of ``shape`` (rows, cols).

    ``region`` is a fraction (the central box of that fraction of width and height) or an explicit
    ``(x0, y0, x1, y1)`` in output pixels; ``None`` means the central 50 %.
    """
    rows, cols = shape
    if region is None or np.isscalar(region):
        fraction = DEFAULT_FRACTION if region is None else float(region)  # type: ignore[arg-type]
        if not 0.0 < fraction <= 1.0:
            raise UrushiInputError(f"white region fraction {fraction}; it must be in (0, 1], e.g. 0.5")
        w, h = max(1, round(cols * fraction)), max(1, round(rows * fraction))
        x0, y0 = (cols - w) // 2, (rows - h) // 2
        return x0, y0, x0 + w, y0 + h
    x0, y0, x1, y1 = (int(v) for v in region)  # type: ignore[union-attr]
    if not (0 <= x0 < x1 <= cols and 0 <= y0 < y1 <= rows):
        raise UrushiInputError(f"white region {(x0, y0, x1, y1)} is not inside the {cols} x {rows} white image; "
                               f"give x0 y0 x1 y1 in half-resolution pixels")
    return x0, y0, x1, y1


def robust_mean(values: np.ndarray) -> float:
    """Mean of ``values`` after dropping those beyond 3 robust standard deviations of the median."""
    values = np.asarray(values, dtype=np.float64)
    median = np.median(values)
    spread = 1.4826 * np.median(np.abs(values - median))
    keep = values if spread == 0 else values[np.abs(values - median) <= OUTLIER_SIGMAS * spread]
    return float(keep.mean())


def white_factor(rgb: np.ndarray, valid: np.ndarray, region: float | Sequence[int] | None) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """Per-channel robust mean of the white image over the region, and the region's box.

    Raises
    ------
    UrushiInputError
        When the white is clipped in every frame somewhere in the region, or not positive.
    """
    x0, y0, x1, y1 = region_box(valid.shape, region)
    inside = valid[y0:y1, x0:x1]
    if not inside.all():
        raise UrushiInputError(f"white reference: {int((~inside).sum())} of {inside.size} pixels of its region are "
                               f"clipped in every frame; add a shorter exposure of the white standard")
    patch = rgb[y0:y1, x0:x1].reshape(-1, rgb.shape[-1])
    factor = np.array([robust_mean(patch[:, c]) for c in range(patch.shape[1])])
    if not np.all(factor > 0):
        raise UrushiInputError(f"white reference: mean {factor.tolist()} DN/s is not positive in every channel; "
                               f"expose the white standard longer or check the white-reference files")
    return factor, (x0, y0, x1, y1)
