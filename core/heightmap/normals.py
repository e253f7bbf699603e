"""Surface normals of a height map on a regular grid: the estimator registry :data:`NORMAL_METHODS`.

Every estimator returns unit normals oriented to +z, NaN where no normal can be estimated,
and the boolean mask of points with a normal. Lateral offsets are physical (``di·dx``,
``dj·dy``), so anisotropic pitch is handled exactly.

``pca`` (paper §3.2, MATLAB ``pcnormals``)
    Total-least-squares plane through the k nearest valid neighbours; see :mod:`.pca` (which
    neighbours, ties, the closed-form fast path).
``gradient``
    Central differences (z[i+1] − z[i−1]) / 2h; one-sided where only one neighbour is valid.
``plane3x3``
    Vertical least-squares plane over the valid points of the 3 × 3 neighbourhood
    (at least 3, not collinear).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from ..util.errors import UrushiInputError
from ..util.progress import ProgressCallback
from . import pca as _pca
from .pca import neighbour_offsets, pca_normals, stencil_is_planar

__all__ = ["NORMAL_METHODS", "ESTIMATORS", "band_slopes", "central_slopes", "estimate", "gradient_normals", "neighbour_offsets",
           "noise_gain", "pca_normals", "plane3x3_normals", "slopes_to_normals", "stencil", "stencil_is_planar"]


def noise_gain(offsets: np.ndarray, pitch: tuple[float, float]) -> float:
    """G with R_noise² ≈ G·σz² for a least-squares plane over ``offsets`` (first order).

    The slope variance of a least-squares plane fitted to heights with white noise σz is
    σz²·[(XᵀX)⁻¹]; summed over both slopes this is the trace. With the cross stencil
    (0,0), (±1,0), (0,±1) this is 1/(2dx²) + 1/(2dy²): central differences.

    Examples
    --------
    >>> noise_gain(np.array([[0, 0], [1, 0], [0, 1], [-1, 0], [0, -1]]), (1.0, 1.0))
    1.0
    """
    xy = offsets * np.asarray(pitch, dtype=np.float64)
    xy = xy - xy.mean(axis=0)
    return float(np.trace(np.linalg.inv(xy.T @ xy)))


def slopes_to_normals(zx: np.ndarray, zy: np.ndarray, out: Optional[np.ndarray] = None,
                      g2: Optional[np.ndarray] = None) -> np.ndarray:
    """Unit normals (−z_x, −z_y, 1)/√(1 + z_x² + z_y²), shape ``(..., 3)``, into ``out`` if given.

    ``g2``: z_x² + z_y² if already computed (the Sdq pass has it).

    Examples
    --------
    >>> slopes_to_normals(np.array([0.0]), np.array([1.0])).round(4).tolist()
    [[-0.0, -0.7071, 0.7071]]
    """
    zx, zy = np.atleast_1d(np.asarray(zx, dtype=np.float64)), np.atleast_1d(np.asarray(zy, dtype=np.float64))
    out = np.empty(zx.shape + (3,)) if out is None else out
    for r0 in range(0, zx.shape[0], _pca.BAND_ROWS):  # in bands of rows: the temporaries stay in cache
        band = slice(r0, r0 + _pca.BAND_ROWS)
        bx, by, o = zx[band], zy[band], out[band]
        if g2 is None:
            inv = bx * bx
            inv += by * by
            inv += 1.0
        else:
            inv = 1.0 + g2[band]
        np.sqrt(inv, out=inv)
        np.divide(1.0, inv, out=inv)
        o[..., 2] = inv  # component by component into ``out``: no stacked temporary
        np.negative(inv, out=inv)
        np.multiply(bx, inv, out=o[..., 0])
        np.multiply(by, inv, out=o[..., 1])
    return out


def central_slopes(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """z_x and z_y by central differences, one-sided next to an invalid point, NaN if neither."""
    return _diff(z, mask, pitch[0], axis=1), _diff(z, mask, pitch[1], axis=0)


def band_slopes(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float], r0: int,
                r1: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`central_slopes` of rows ``r0:r1`` only, from those rows and one row either side.

    Equal to ``central_slopes(z, mask, pitch)`` cut to ``r0:r1`` (each difference reads only its
    neighbours; the one-sided differences at the cut-off halo rows are discarded).

    Examples
    --------
    >>> z = np.arange(30.0).reshape(6, 5) ** 2
    >>> m = np.ones(z.shape, bool)
    >>> all(np.array_equal(a, b[2:4]) for a, b in zip(band_slopes(z, m, (1.0, 1.0), 2, 4),
    ...                                                   central_slopes(z, m, (1.0, 1.0))))
    True
    """
    lo, hi = max(0, r0 - 1), min(z.shape[0], r1 + 1)
    return _diff(z[r0:r1], mask[r0:r1], pitch[0], axis=1), _diff(z[lo:hi], mask[lo:hi], pitch[1], axis=0)[r0 - lo:r1 - lo]


def _diff(z: np.ndarray, mask: np.ndarray, h: float, axis: int) -> np.ndarray:
    def cut(a: np.ndarray, lo: int, hi: int) -> np.ndarray:  # a[lo:hi] along ``axis``, no transposed copies
        return a[:, lo:hi] if axis == 1 else a[lo:hi]

    n = z.shape[axis]
    out = np.empty(z.shape)
    # Interior points with both neighbours valid: central difference over 2h (the common case).
    inner = cut(out, 1, n - 1)
    np.subtract(cut(z, 2, n), cut(z, 0, n - 2), out=inner)
    inner *= 0.5 / h
    if mask.all() and n > 1:  # a full map (most scans): one-sided differences on the two border lines only
        np.subtract(cut(z, 1, 2), cut(z, 0, 1), out=cut(out, 0, 1))
        np.subtract(cut(z, n - 1, n), cut(z, n - 2, n - 1), out=cut(out, n - 1, n))
        cut(out, 0, 1)[...] /= h
        cut(out, n - 1, n)[...] /= h
        return out
    both = cut(mask, 2, n) & cut(mask, 0, n - 2) & cut(mask, 1, n - 1)
    inner[~both] = np.nan
    cut(out, 0, 1)[...] = np.nan
    cut(out, n - 1, n)[...] = np.nan
    # The rest: one-sided over the one valid neighbour (border lines, next to drop-outs).
    pair = cut(mask, 1, n) & cut(mask, 0, n - 1)  # pair[i]: points i and i+1 both valid
    fwd_ok, bwd_ok = np.zeros(mask.shape, bool), np.zeros(mask.shape, bool)
    cut(fwd_ok, 0, n - 1)[...] = pair
    cut(bwd_ok, 1, n)[...] = pair
    idx = np.nonzero(fwd_ok ^ bwd_ok)
    fwd = fwd_ok[idx]
    step = np.where(fwd, 1, -1)
    other = (idx[0], idx[1] + step) if axis == 1 else (idx[0] + step, idx[1])
    out[idx] = np.where(fwd, z[other] - z[idx], z[idx] - z[other]) / h
    return out


def gradient_normals(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Normals from central differences (see module docstring); returns ``(normals, valid)``.

    ``roughness()`` makes the same normals band by band (:func:`.statistics.band_statistics`).
    """
    zx, zy = central_slopes(z, mask, pitch)
    valid = mask & np.isfinite(zx) & np.isfinite(zy)
    normals = slopes_to_normals(zx, zy)
    if not valid.all():
        normals[~valid] = np.nan
    return normals, valid


def _solve_lsq(cov: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    cxx, cxy, cyy, cxz, cyz = cov[:, 0, 0], cov[:, 0, 1], cov[:, 1, 1], cov[:, 0, 2], cov[:, 1, 2]
    det = cxx * cyy - cxy * cxy
    ok = det > 1e-10 * cxx * cyy
    det = np.where(ok, det, 1.0)
    zx = (cyy * cxz - cxy * cyz) / det
    zy = (cxx * cyz - cxy * cxz) / det
    return slopes_to_normals(zx, zy), ok


def _square_stencil(pitch: tuple[float, float], k: int) -> np.ndarray:
    di, dj = np.meshgrid([-1, 0, 1], [-1, 0, 1])
    return np.stack([di.ravel(), dj.ravel()], axis=1)


def _plane3x3_band(zp: np.ndarray, mp: np.ndarray, rows, pad: tuple[int, int], nx: int,
                   pitch: tuple[float, float], out: np.ndarray) -> np.ndarray:
    """Closed form where all 9 points are valid: the x weights are −dx, 0, dx in each of 3 rows, so
    the least-squares slope is z_x = Σ_rows (z[+1] − z[−1]) / (6 dx) (likewise z_y); ``ok``."""
    hy, hx = pad

    def shifted(arr: np.ndarray, di: int, dj: int) -> np.ndarray:
        return arr[_pca._shift(rows, hy + dj), hx + di:hx + di + nx]

    ok = shifted(mp, 0, 0).copy()
    sx, sy = np.zeros(ok.shape), np.zeros(ok.shape)
    for d in (-1, 0, 1):
        sx += shifted(zp, 1, d) - shifted(zp, -1, d)
        sy += shifted(zp, d, 1) - shifted(zp, d, -1)
        for e in (-1, 0, 1):
            ok &= shifted(mp, d, e)
    out[...] = slopes_to_normals(sx / (6.0 * pitch[0]), sy / (6.0 * pitch[1]))
    out[~ok] = np.nan
    return ok


def plane3x3_normals(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float],
                     progress: Optional[ProgressCallback] = None) -> tuple[np.ndarray, np.ndarray]:
    """Normals of the least-squares plane over the valid 3 × 3 neighbourhood."""
    return _pca.local_fits(z, mask, pitch, _square_stencil(pitch, 9), None, _solve_lsq, fast=_plane3x3_band,
                           progress=progress, label="plane3x3 normals")


@dataclass(frozen=True)
class NormalMethod:
    """One normal estimator: how to run it, its interior stencil, whether k applies."""

    run: Callable[..., tuple[np.ndarray, np.ndarray]]  #: (z, mask, pitch, k, progress) -> (normals, valid)
    stencil: Callable[[tuple[float, float], int], np.ndarray]  #: (pitch, k) -> offsets (m, 2)
    uses_k: bool
    about: str


#: The estimators by name (the CLI's ``--normals`` and the panel's enum list these).
NORMAL_METHODS: dict[str, NormalMethod] = {
    "pca": NormalMethod(lambda z, m, p, k, prog: pca_normals(z, m, p, k, prog), neighbour_offsets, True,
                        "plane through the k nearest points, as MATLAB pcnormals"),
    "gradient": NormalMethod(lambda z, m, p, k, prog: gradient_normals(z, m, p),
                             lambda p, k: np.array([[0, 0], [1, 0], [0, 1], [-1, 0], [0, -1]]), False,
                             "central differences"),
    "plane3x3": NormalMethod(lambda z, m, p, k, prog: plane3x3_normals(z, m, p, prog), _square_stencil, False,
                             "least-squares plane over 3 x 3 points"),
}
ESTIMATORS: tuple[str, ...] = tuple(NORMAL_METHODS)


def _method(estimator: str) -> NormalMethod:
    try:
        return NORMAL_METHODS[estimator]
    except KeyError:
        raise UrushiInputError(f"--normals {estimator!r} unknown; use one of {', '.join(NORMAL_METHODS)}") from None


def stencil(estimator: str, pitch: tuple[float, float], k: int) -> np.ndarray:
    """The interior stencil (offsets of the points a normal depends on) of an estimator."""
    return _method(estimator).stencil(pitch, k)


def estimate(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float], estimator: str = "pca", k: int = 6,
             progress: Optional[ProgressCallback] = None) -> tuple[np.ndarray, np.ndarray]:
    """Run the estimator named ``estimator``; returns ``(normals (ny, nx, 3), valid (ny, nx))``."""
    return _method(estimator).run(z, mask, pitch, k, progress)
