"""Surface normals of a height map on a regular grid: ``pca``, ``gradient``, ``plane3x3``.

All three return unit normals oriented to +z, NaN where no normal can be estimated, and
the boolean mask of points with a normal. Lateral offsets are physical (``di·dx``,
``dj·dy``), so anisotropic pitch is handled exactly.

``pca`` (paper §3.2, MATLAB ``pcnormals``)
    Total-least-squares plane through the k nearest valid neighbours (the query point
    counts as one of the k, as in ``pcnormals``): the neighbourhood mean is subtracted
    before the covariance is formed (two passes, float64, heights relative to the query
    point, so a far-away origin or float32 input cannot cancel), and the normal is the
    eigenvector of the smallest eigenvalue. *Which* neighbours: the grid offsets sorted by
    physical distance, ties broken by the angle of the offset measured from +x towards +y
    in [0°, 360°). On a square grid k = 6 is therefore the query point, its four edge
    neighbours (+x, +y, −x, −y) and the +x+y diagonal — the same stencil at every interior
    point. Near the border or drop-outs the next candidates in that order replace missing
    points; a point with fewer than k valid candidates, or whose neighbours are collinear,
    gets no normal.
``gradient``
    Central differences (z[i+1] − z[i−1]) / 2h; one-sided where only one neighbour is valid.
``plane3x3``
    Vertical least-squares plane over the valid points of the 3 × 3 neighbourhood
    (at least 3, not collinear).
"""

from __future__ import annotations

import math
from typing import Callable, Optional

import numpy as np

from ..util.errors import UrushiInputError
from ..util.progress import ProgressCallback, report

ESTIMATORS = ("pca", "gradient", "plane3x3")
#: Rows processed at once by the local fits: bounds memory to a few hundred MB at 2001².
BAND_ROWS = 128


def neighbour_offsets(pitch: tuple[float, float], count: int) -> np.ndarray:
    """The ``count`` grid offsets nearest in physical distance, in the documented order.

    Parameters
    ----------
    pitch
        ``(dx, dy)`` in metres.
    count
        Number of offsets (the first is ``(0, 0)``, the query point).

    Returns
    -------
    numpy.ndarray
        ``(count, 2)`` integers ``(di, dj)``: column and row offsets.
    """
    dx, dy = pitch
    reach = 1
    while True:
        lx = max(1, math.ceil(reach * max(dx, dy) / dx))
        ly = max(1, math.ceil(reach * max(dx, dy) / dy))
        di, dj = np.meshgrid(np.arange(-lx, lx + 1), np.arange(-ly, ly + 1))
        di, dj = di.ravel(), dj.ravel()
        dist2 = (di * dx) ** 2 + (dj * dy) ** 2
        complete = dist2 <= min(lx * dx, ly * dy) ** 2 * (1 + 1e-12)  # every offset up to this radius is present
        if np.count_nonzero(complete) >= count:
            break
        reach += 1
    di, dj, dist2 = di[complete], dj[complete], dist2[complete]
    # Round the distance so that equal distances tie exactly, then order ties by angle.
    scale = min(dx, dy) ** 2
    key_dist = np.round(dist2 / scale, 9)
    angle = np.mod(np.arctan2(dj * dy, di * dx), 2 * np.pi)
    order = np.lexsort((np.round(angle, 12), key_dist))[:count]
    return np.stack([di[order], dj[order]], axis=1)


def stencil_is_planar(offsets: np.ndarray, pitch: tuple[float, float]) -> bool:
    """True if the lateral positions of ``offsets`` span a plane (are not collinear)."""
    xy = offsets * np.asarray(pitch)
    xy = xy - xy.mean(axis=0)
    s = np.linalg.svd(xy, compute_uv=False)
    return bool(s.size >= 2 and s[1] > 1e-9 * s[0])


def noise_gain(offsets: np.ndarray, pitch: tuple[float, float]) -> float:
    """G with R_noise² ≈ G·σz² for a least-squares plane over ``offsets`` (first order).

    The slope variance of a least-squares plane fitted to heights with white noise σz is
    σz²·[(XᵀX)⁻¹]; summed over both slopes this is the trace. With the cross stencil
    (0,0), (±1,0), (0,±1) this is 1/(2dx²) + 1/(2dy²): central differences.
    """
    xy = offsets * np.asarray(pitch, dtype=np.float64)
    xy = xy - xy.mean(axis=0)
    return float(np.trace(np.linalg.inv(xy.T @ xy)))


def stencil(estimator: str, pitch: tuple[float, float], k: int) -> np.ndarray:
    """The interior stencil (offsets of the points a normal depends on) of an estimator."""
    if estimator == "pca":
        return neighbour_offsets(pitch, k)
    if estimator == "gradient":
        return np.array([[0, 0], [1, 0], [0, 1], [-1, 0], [0, -1]])
    if estimator == "plane3x3":
        di, dj = np.meshgrid([-1, 0, 1], [-1, 0, 1])
        return np.stack([di.ravel(), dj.ravel()], axis=1)
    raise UrushiInputError(f"normals: unknown estimator {estimator!r}; use one of {', '.join(ESTIMATORS)}")


def slopes_to_normals(zx: np.ndarray, zy: np.ndarray) -> np.ndarray:
    """Unit normals (−z_x, −z_y, 1)/√(1 + z_x² + z_y²), shape ``(..., 3)``."""
    inv = 1.0 / np.sqrt(1.0 + zx * zx + zy * zy)
    return np.stack([-zx * inv, -zy * inv, inv], axis=-1)


def central_slopes(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """z_x and z_y by central differences, one-sided next to an invalid point, NaN if neither."""
    return _diff(z, mask, pitch[0], axis=1), _diff(z, mask, pitch[1], axis=0)


def _diff(z: np.ndarray, mask: np.ndarray, h: float, axis: int) -> np.ndarray:
    zt, mt = (z, mask) if axis == 1 else (z.T, mask.T)
    zp = np.pad(np.where(mt, zt, 0.0), ((0, 0), (1, 1)))
    mp = np.pad(mt, ((0, 0), (1, 1)))
    fwd_ok, bwd_ok = mp[:, 2:] & mt, mp[:, :-2] & mt
    fwd = (zp[:, 2:] - zt) / h
    bwd = (zt - zp[:, :-2]) / h
    out = np.full(zt.shape, np.nan)
    both = fwd_ok & bwd_ok
    out[both] = (zp[:, 2:][both] - zp[:, :-2][both]) / (2 * h)
    only_f, only_b = fwd_ok & ~bwd_ok, bwd_ok & ~fwd_ok
    out[only_f] = fwd[only_f]
    out[only_b] = bwd[only_b]
    return out if axis == 1 else out.T


def gradient_normals(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float],
                     slopes: Optional[tuple[np.ndarray, np.ndarray]] = None) -> tuple[np.ndarray, np.ndarray]:
    """Normals from central differences (see module docstring); returns ``(normals, valid)``.

    ``slopes``: the result of :func:`central_slopes` if already computed.
    """
    zx, zy = central_slopes(z, mask, pitch) if slopes is None else slopes
    valid = mask & np.isfinite(zx) & np.isfinite(zy)
    normals = slopes_to_normals(zx, zy)
    normals[~valid] = np.nan
    return normals, valid


def _local_fits(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float], offsets: np.ndarray,
                k: Optional[int], solve: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
                progress: Optional[ProgressCallback], label: str) -> tuple[np.ndarray, np.ndarray]:
    """Per point: de-meaned covariance of the (first k valid of the) neighbours at ``offsets``.

    ``solve(cov (m, 3, 3), n (m,)) -> (normals (m, 3), ok (m,))`` turns covariances into normals.
    Work is done in bands of rows so memory stays bounded.
    """
    ny, nx = z.shape
    dx, dy = pitch
    hx, hy = int(np.abs(offsets[:, 0]).max()), int(np.abs(offsets[:, 1]).max())
    zp = np.pad(np.where(mask, z, 0.0), ((hy, hy), (hx, hx)))
    mp = np.pad(mask, ((hy, hy), (hx, hx)))
    normals = np.full((ny, nx, 3), np.nan)
    valid = np.zeros((ny, nx), dtype=bool)
    need = 3 if k is None else k
    for r0 in range(0, ny, BAND_ROWS):
        r1 = min(ny, r0 + BAND_ROWS)

        def shifted(a: np.ndarray, di: int, dj: int) -> np.ndarray:
            return a[r0 + hy + dj:r1 + hy + dj, hx + di:hx + di + nx]

        centre = shifted(mp, 0, 0)
        zc = shifted(zp, 0, 0)
        count = np.zeros(centre.shape, dtype=np.int32)
        used = []
        for di, dj in offsets:
            w = shifted(mp, di, dj) & centre
            if k is not None:
                w &= count < k
            count += w
            if w.any():
                used.append((di * dx, dj * dy, w, shifted(zp, di, dj) - zc))
        n = np.maximum(count, 1).astype(np.float64)
        mx = sum(x * w for x, _, w, _ in used) / n
        my = sum(y * w for _, y, w, _ in used) / n
        mz = sum(np.where(w, d, 0.0) for _, _, w, d in used) / n
        cov = np.zeros(centre.shape + (6,))
        for x, y, w, d in used:
            ex, ey, ez = (x - mx) * w, (y - my) * w, np.where(w, d - mz, 0.0)
            cov[..., 0] += ex * ex
            cov[..., 1] += ex * ey
            cov[..., 2] += ex * ez
            cov[..., 3] += ey * ey
            cov[..., 4] += ey * ez
            cov[..., 5] += ez * ez
        ok = centre & (count >= need)
        c = cov[ok]
        full = np.empty((c.shape[0], 3, 3))
        full[:, 0, 0], full[:, 0, 1], full[:, 0, 2] = c[:, 0], c[:, 1], c[:, 2]
        full[:, 1, 0], full[:, 1, 1], full[:, 1, 2] = c[:, 1], c[:, 3], c[:, 4]
        full[:, 2, 0], full[:, 2, 1], full[:, 2, 2] = c[:, 2], c[:, 4], c[:, 5]
        band_normals, band_ok = solve(full, count[ok])
        idx = np.flatnonzero(ok)
        rows, cols = np.unravel_index(idx[band_ok], ok.shape)
        normals[r0 + rows, cols] = band_normals[band_ok]
        valid[r0 + rows, cols] = True
        report(progress, r1 / ny, f"{label}: rows {r1}/{ny}")
    return normals, valid


def _solve_tls(cov: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    w, v = np.linalg.eigh(cov)  # ascending eigenvalues
    normals = v[:, :, 0]
    ok = w[:, 1] > 1e-10 * w[:, 2]  # a second zero eigenvalue: collinear neighbours, no plane
    normals = np.where(normals[:, 2:3] < 0, -normals, normals)
    return normals, ok


def _solve_lsq(cov: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    cxx, cxy, cyy, cxz, cyz = cov[:, 0, 0], cov[:, 0, 1], cov[:, 1, 1], cov[:, 0, 2], cov[:, 1, 2]
    det = cxx * cyy - cxy * cxy
    ok = det > 1e-10 * cxx * cyy
    det = np.where(ok, det, 1.0)
    zx = (cyy * cxz - cxy * cyz) / det
    zy = (cxx * cyz - cxy * cxz) / det
    return slopes_to_normals(zx, zy), ok


def pca_normals(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float], k: int = 6,
                progress: Optional[ProgressCallback] = None) -> tuple[np.ndarray, np.ndarray]:
    """Normals by PCA of the k nearest valid neighbours (see module docstring).

    Raises
    ------
    UrushiInputError
        ``k < 3``, or a pitch so anisotropic that the k nearest points lie on one line.
    """
    if int(k) != k or k < 3:
        raise UrushiInputError(f"normals: k = {k} neighbours cannot define a plane; use k >= 3 (default 6)")
    k = int(k)
    first = neighbour_offsets(pitch, k)
    if not stencil_is_planar(first, pitch):
        need = next(n for n in range(k + 1, 10 * k + 50) if stencil_is_planar(neighbour_offsets(pitch, n), pitch))
        raise UrushiInputError(
            f"normals: with pitch dx = {pitch[0]:.3g} m, dy = {pitch[1]:.3g} m the {k} nearest points lie on one "
            f"line, so no plane fits; use k >= {need}, or --normals gradient")
    # Candidates beyond the first k replace neighbours missing at the border or at drop-outs.
    candidates = neighbour_offsets(pitch, max(4 * k, k + 16))
    return _local_fits(z, mask, pitch, candidates, k, _solve_tls, progress, f"pca normals (k={k})")


def plane3x3_normals(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float],
                     progress: Optional[ProgressCallback] = None) -> tuple[np.ndarray, np.ndarray]:
    """Normals of the least-squares plane over the valid 3 × 3 neighbourhood."""
    return _local_fits(z, mask, pitch, stencil("plane3x3", pitch, 9), None, _solve_lsq, progress,
                       "plane3x3 normals")


def estimate(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float], estimator: str = "pca", k: int = 6,
             progress: Optional[ProgressCallback] = None,
             slopes: Optional[tuple[np.ndarray, np.ndarray]] = None) -> tuple[np.ndarray, np.ndarray]:
    """Dispatch to the estimator by name; returns ``(normals (ny, nx, 3), valid (ny, nx))``."""
    if estimator == "pca":
        return pca_normals(z, mask, pitch, k, progress)
    if estimator == "gradient":
        return gradient_normals(z, mask, pitch, slopes)
    if estimator == "plane3x3":
        return plane3x3_normals(z, mask, pitch, progress)
    raise UrushiInputError(f"normals: unknown estimator {estimator!r}; use one of {', '.join(ESTIMATORS)}")
