"""Tileable height maps: the registry :data:`TILE_METHODS` (``none``, ``periodic``, ``mirror``).

A 0.5 mm scan must cover an object many times its size, so its maps must repeat without a
seam. Two ways, both exact for the heights:

``periodic``
    The periodic component of Moisan's periodic-plus-smooth decomposition (J. Math. Imaging
    Vis. 39, 2011): z = p + s, where s is the smooth (harmonic inside) image that carries the
    jumps between opposite edges and p is periodic. Only s is removed: it is a solution of
    Laplace's equation driven by the edge jumps, so it holds wavelengths of the scan's size
    (a "periodic detrend"), and the relief at the window scale and below is untouched. The
    wrap-around of p has no height step; its slopes are continuous to the order of s's.
``mirror``
    The scan and its three mirror images (2 × 2, twice the size): heights are continuous
    across every seam, slopes change sign there (a kink); the normals are exact mirror images.
``none``
    The scan as measured: its maps show a seam when repeated.

Invalid points are filled first (:func:`fill_invalid`): a map needs a value at every texel.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy import ndimage

from ..util.errors import UrushiInputError


@dataclass(frozen=True)
class TileMethod:
    """One way of making a map repeat: the transform of the heights, the size factor, wrap-around."""

    transform: Callable[[np.ndarray], np.ndarray]  #: heights (ny, nx) → heights of the repeating tile
    wraps: bool                                     #: the tile's neighbourhoods wrap around its edges
    about: str


def periodic_component(z: np.ndarray) -> np.ndarray:
    """Periodic component p of Moisan's decomposition z = p + s (module docstring), float64.

    Examples
    --------
    >>> z = np.add.outer(np.arange(4.0), np.arange(5.0))   # a ramp: the worst seam
    >>> p = periodic_component(z)
    >>> bool(abs((p[0] - p[-1]).mean()) < abs((z[0] - z[-1]).mean()))
    True
    """
    z = np.asarray(z, dtype=np.float64)
    ny, nx = z.shape
    v = np.zeros_like(z)
    v[0, :] += z[-1, :] - z[0, :]
    v[-1, :] += z[0, :] - z[-1, :]
    v[:, 0] += z[:, -1] - z[:, 0]
    v[:, -1] += z[:, 0] - z[:, -1]
    cy = np.cos(2.0 * np.pi * np.arange(ny) / ny)[:, None]
    cx = np.cos(2.0 * np.pi * np.arange(nx) / nx)[None, :]
    denom = 2.0 * cx + 2.0 * cy - 4.0
    denom[0, 0] = 1.0  # the mean of s is free: keep the mean of z in p
    s_hat = np.fft.fft2(v) / denom
    s_hat[0, 0] = 0.0
    return z - np.real(np.fft.ifft2(s_hat))


def mirror_tile(z: np.ndarray) -> np.ndarray:
    """The 2 × 2 mirror tile ``[[z, z⇆], [z⇅, z⇆⇅]]`` (module docstring)."""
    top = np.concatenate([z, z[:, ::-1]], axis=1)
    return np.concatenate([top, top[::-1]], axis=0)


#: The tiling methods by name (the CLI's ``--tileable`` choices).
TILE_METHODS: dict[str, TileMethod] = {
    "none": TileMethod(lambda z: z, False, "the scan as measured (a seam where it repeats)"),
    "periodic": TileMethod(periodic_component, True, "periodic component of the periodic-plus-smooth "
                                                     "decomposition (Moisan 2011): seamless, same size"),
    "mirror": TileMethod(mirror_tile, True, "2 x 2 mirror images: seamless heights, twice the size"),
}


def tile_method(name: str) -> TileMethod:
    """The :data:`TILE_METHODS` entry ``name``, or a one-line error naming the choices."""
    try:
        return TILE_METHODS[name]
    except KeyError:
        raise UrushiInputError(f"--tileable {name!r} unknown; use one of {', '.join(TILE_METHODS)}") from None


def fill_invalid(z: np.ndarray, mask: np.ndarray, max_passes: int = 64) -> np.ndarray:
    """Heights with every invalid point replaced by the mean of its valid 3 × 3 neighbours, repeated.

    Holes fill from their rim inwards (normalized filtering over valid points), so a filled
    point never takes a value from outside the range of the heights around it.

    Raises
    ------
    UrushiInputError
        A hole too large to fill in ``max_passes`` passes (its maps would be invented).
    """
    out = np.where(mask, z, 0.0).astype(np.float64)
    known = mask.copy()
    for _ in range(max_passes):
        if known.all():
            return out
        num = ndimage.uniform_filter(np.where(known, out, 0.0), size=3, mode="nearest")
        den = ndimage.uniform_filter(known.astype(np.float64), size=3, mode="nearest")
        grow = ~known & (den > 0)
        out[grow] = num[grow] / den[grow]
        known = known | grow
    if not known.all():
        raise UrushiInputError(f"maps: the scan has a hole wider than {2 * max_passes} points; crop it away "
                               "(--crop) before making maps")
    return out
