"""Pixel quadrature of the analytic curved fit: point samples → camera-pixel box averages.

A camera pixel integrates radiance over its area; the analytic model samples it at
``supersample``² sub-pixel centres. :func:`pixel_weights` turns the samples into the box
average to O(h⁴); :func:`pixel_footprint` and :func:`supersample_for` size s so that the
quadrature's bias of m stays below a target.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy import sparse

from ...optics import microfacet as mf

if TYPE_CHECKING:
    from .geometry import Geometry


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
