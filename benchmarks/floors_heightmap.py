"""Floors for the height-map stage (issue 17): the same arithmetic once, plain numpy, no extra passes.

``pca_floor``: for every interior point of a fully valid map, the 3 × 3 covariance of the
k = 6 stencil (the point, ±x, ±y and the +x+y diagonal) in closed form and its smallest
eigenvector analytically (trigonometric eigenvalue, then the cross product of two rows of
C − λI). No masks, no border handling, no detrend, no statistics: what Urushi's
``roughness()`` is measured against. ``gradient_floor``: central differences of the interior
and the unit normals (−z_x, −z_y, 1)/‖·‖.
"""

from __future__ import annotations

import math

import numpy as np

STENCIL = ((1, 0), (0, 1), (-1, 0), (0, -1), (1, 1))  # besides the query point (0, 0)


#: Rows per band: the floor works band by band like Urushi does, so both use the cache alike.
BAND_ROWS = 64


def _banded(band, z: np.ndarray, pitch: tuple[float, float]) -> np.ndarray:
    """Interior normals ``(ny − 2, nx − 2, 3)`` computed ``BAND_ROWS`` rows at a time by ``band``."""
    ny, nx = z.shape
    out = np.empty((ny - 2, nx - 2, 3))
    for r0 in range(1, ny - 1, BAND_ROWS):
        r1 = min(ny - 1, r0 + BAND_ROWS)
        out[r0 - 1:r1 - 1] = band(z[r0 - 1:r1 + 1], pitch)
    return out


def pca_floor(z: np.ndarray, pitch: tuple[float, float]) -> np.ndarray:
    """Normals ``(ny − 2, nx − 2, 3)`` of the interior points (k = 6 PCA, closed form)."""
    return _banded(_pca_band, z, pitch)


def _pca_band(z: np.ndarray, pitch: tuple[float, float]) -> np.ndarray:
    ny, nx = z.shape
    centre = z[1:-1, 1:-1]
    xy = np.array([(0, 0), *STENCIL], dtype=np.float64) * np.asarray(pitch)
    ex, ey = (xy - xy.mean(axis=0)).T
    d = [z[1 + dj:ny - 1 + dj, 1 + di:nx - 1 + di] - centre for di, dj in STENCIL]
    mz = sum(d) / 6.0
    p = sum(ex[j + 1] * dj for j, dj in enumerate(d))
    q = sum(ey[j + 1] * dj for j, dj in enumerate(d))
    r = mz * mz + sum((dj - mz) ** 2 for dj in d)
    a, b, c = float(ex @ ex), float(ex @ ey), float(ey @ ey)
    m = (a + c + r) / 3.0
    s = np.sqrt(((a - m) ** 2 + (c - m) ** 2 + (r - m) ** 2 + 2.0 * (b * b + p * p + q * q)) / 6.0)
    ba, bc, br, bb, bp, bq = (a - m) / s, (c - m) / s, (r - m) / s, b / s, p / s, q / s
    det = ba * (bc * br - bq * bq) - bb * (bb * br - bq * bp) + bp * (bb * bq - bc * bp)
    lam = m + 2.0 * s * np.cos(np.arccos(np.clip(0.5 * det, -1.0, 1.0)) / 3.0 + 2.0 * math.pi / 3.0)
    # eigenvector: cross product of the first two rows of C − λI
    r0 = (a - lam, np.full_like(lam, b), p)
    r1 = (np.full_like(lam, b), c - lam, q)
    n = np.stack([r0[1] * r1[2] - r0[2] * r1[1], r0[2] * r1[0] - r0[0] * r1[2], r0[0] * r1[1] - r0[1] * r1[0]], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return np.where(n[..., 2:3] < 0, -n, n)


def gradient_floor(z: np.ndarray, pitch: tuple[float, float]) -> np.ndarray:
    """Normals ``(ny − 2, nx − 2, 3)`` of the interior points from central differences."""
    return _banded(_gradient_band, z, pitch)


def _gradient_band(z: np.ndarray, pitch: tuple[float, float]) -> np.ndarray:
    zx = (z[1:-1, 2:] - z[1:-1, :-2]) / (2.0 * pitch[0])
    zy = (z[2:, 1:-1] - z[:-2, 1:-1]) / (2.0 * pitch[1])
    inv = 1.0 / np.sqrt(1.0 + zx * zx + zy * zy)
    return np.stack([-zx * inv, -zy * inv, inv], axis=-1)
