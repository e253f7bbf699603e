"""PCA normals (paper §3.2, MATLAB ``pcnormals``): a closed-form fast path and a general path.

Total-least-squares plane through the k nearest valid neighbours (the query point counts as
one of the k, as in ``pcnormals``): the normal is the eigenvector of the smallest eigenvalue
of the de-meaned 3 × 3 covariance (float64, heights relative to the query point, so a
far-away origin or float32 input cannot cancel). *Which* neighbours: the grid offsets sorted
by physical distance, ties broken by the angle of the offset measured from +x towards +y in
[0°, 360°) (:func:`neighbour_offsets`). On a square grid k = 6 is therefore the query point,
its four edge neighbours and the +x+y diagonal; :func:`tie_choices` lists the other equally
near choices (the R they give is the systematic ``R_tie_range``).

Fast path (every interior point whose k stencil points are valid): the lateral block of the
covariance is a constant of the stencil, the z column needs k shifted differences, the
smallest eigenvalue λ comes from the trigonometric closed form of a symmetric 3 × 3 and the
normal from the 2 × 2 solve (A_xy − λI)·n_xy = −c_z, n_z = 1, which is well conditioned
because λ ≪ the lateral eigenvalues (its error moves n by ~1e-16 rad). General path (border,
drop-outs, steep points where that solve is ill-conditioned): the next candidates in order
replace missing neighbours, ``numpy.linalg.eigh`` solves each covariance; a point with fewer
than k valid candidates, or collinear neighbours, gets no normal.
"""

from __future__ import annotations

import functools
import itertools
import math
from typing import Callable, Optional, Union

import numpy as np

from ..util.errors import UrushiInputError
from ..util.progress import ProgressCallback, report

#: Rows per band of the fast path (bounds its temporaries to a few MB at 2001 columns).
BAND_ROWS = 64
#: Points per chunk of the general path.
CHUNK_POINTS = 1 << 16
#: Most alternative neighbour choices evaluated for the tie range.
MAX_TIE_CHOICES = 24
Rows = Union[slice, np.ndarray]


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

    Examples
    --------
    >>> neighbour_offsets((1.0, 1.0), 6).tolist()
    [[0, 0], [1, 0], [0, 1], [-1, 0], [0, -1], [1, 1]]
    """
    di, dj, key_dist, angle = _candidates(pitch, count)
    order = np.lexsort((np.round(angle, 12), key_dist))[:count]
    return np.stack([di[order], dj[order]], axis=1)


def _candidates(pitch: tuple[float, float], count: int) -> tuple[np.ndarray, ...]:
    """Every offset up to a radius holding ``count`` of them, with rounded distance and angle keys."""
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
    key_dist = np.round(dist2 / min(dx, dy) ** 2, 9)
    return di, dj, key_dist, np.mod(np.arctan2(dj * dy, di * dx), 2 * np.pi)


def stencil_is_planar(offsets: np.ndarray, pitch: tuple[float, float]) -> bool:
    """True if the lateral positions of ``offsets`` span a plane (are not collinear)."""
    xy = offsets * np.asarray(pitch)
    xy = xy - xy.mean(axis=0)
    s = np.linalg.svd(xy, compute_uv=False)
    return bool(s.size >= 2 and s[1] > 1e-9 * s[0])


def _offset_label(di: int, dj: int) -> str:
    return f"({di:+d},{dj:+d})"


def tie_choices(pitch: tuple[float, float], k: int) -> list[tuple[str, np.ndarray]]:
    """Every equally near choice of the k-th neighbours: ``[(label, candidate order), ...]``.

    The first entry is the documented default order. The distance shell that the k-th
    neighbour lies in is split by k (k = 6 on a square grid: one of the four diagonals);
    each choice lists its chosen shell offsets first, then the rest in default order, so the
    same border/drop-out replacement rule applies. No tie (the shell fits whole): one entry.
    The label names the chosen shell offsets as ``(di,dj)`` column and row steps.

    Examples
    --------
    >>> [label for label, _ in tie_choices((1.0, 1.0), 6)]
    ['(+1,+1)', '(-1,+1)', '(-1,-1)', '(+1,-1)']
    """
    order = neighbour_offsets(pitch, max(4 * k, k + 16))
    di, dj, key_dist, _ = _candidates(pitch, max(4 * k, k + 16))
    dist = {(int(a), int(b)): d for a, b, d in zip(di, dj, key_dist)}
    keys = [dist[(int(a), int(b))] for a, b in order]
    shell = [i for i, d in enumerate(keys) if d == keys[k - 1]]
    inside = [i for i in shell if i < k]
    if len(inside) == len(shell):
        return [(" ".join(_offset_label(*order[i]) for i in inside), order)]
    out = []
    for chosen in itertools.combinations(shell, len(inside)):
        rest = [i for i in range(len(order)) if i not in chosen]
        first = [i for i in rest if i < shell[0]]
        ordered = first + list(chosen) + [i for i in rest if i >= shell[0]]
        out.append((" ".join(_offset_label(*order[i]) for i in chosen), order[ordered]))
        if len(out) == MAX_TIE_CHOICES:
            break
    return out


def _shift(rows: Rows, d: int) -> Rows:
    return slice(rows.start + d, rows.stop + d) if isinstance(rows, slice) else rows + d


def _smallest_eigenvalue(a: float, b: float, c: float, p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """λ_min of [[a, b, p], [b, c, q], [p, q, r]] (trigonometric closed form, Smith 1961)."""
    m = (a + c + r) / 3.0
    a0, c0, r0 = a - m, c - m, r - m
    off = b * b + p * p + q * q
    s = np.sqrt((a0 * a0 + c0 * c0 + r0 * r0 + 2.0 * off) / 6.0)
    inv = 1.0 / s
    ba, bc, br, bb, bp, bq = a0 * inv, c0 * inv, r0 * inv, b * inv, p * inv, q * inv
    det = ba * (bc * br - bq * bq) - bb * (bb * br - bq * bp) + bp * (bb * bq - bc * bp)
    phi = np.arccos(np.clip(0.5 * det, -1.0, 1.0)) / 3.0
    return m + 2.0 * s * np.cos(phi + 2.0 * math.pi / 3.0)


def _fast_band(zp: np.ndarray, mp: np.ndarray, rows: Rows, pad: tuple[int, int], nx: int,
               pitch: tuple[float, float], out: np.ndarray, stencil: np.ndarray) -> np.ndarray:
    """Closed-form normals of one band into ``out`` (NaN where not all stencil points are valid); ``ok``."""
    hy, hx = pad
    xy = stencil * np.asarray(pitch, dtype=np.float64)
    ex, ey = (xy - xy.mean(axis=0)).T
    a, b, c = float(np.sum(ex * ex)), float(np.sum(ex * ey)), float(np.sum(ey * ey))  # 6 numbers: no BLAS call

    def shifted(arr: np.ndarray, di: int, dj: int) -> np.ndarray:
        return arr[_shift(rows, hy + dj), hx + di:hx + di + nx]

    zc = shifted(zp, 0, 0)
    ok = shifted(mp, 0, 0).copy()
    shape = zc.shape
    mz, cxz, cyz = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    diffs = []
    for j, (di, dj) in enumerate(stencil[1:], start=1):  # stencil[0] = (0, 0): its difference is 0
        ok &= shifted(mp, di, dj)
        d = shifted(zp, di, dj) - zc
        mz += d
        cxz += float(ex[j]) * d  # Σ ex = 0: no mean to remove from the cross terms
        cyz += float(ey[j]) * d
        diffs.append(d)
    k = len(stencil)
    mz /= k
    czz = mz * mz  # two passes: the query point's term is (0 - mz)²
    for d in diffs:
        d -= mz
        d *= d
        czz += d
    lam = _smallest_eigenvalue(a, b, c, cxz, cyz, czz)
    ma, mc = a - lam, c - lam
    det = ma * mc - b * b
    ok &= det > 1e-6 * a * c  # else steep: the general path solves it
    det = np.where(ok, det, 1.0)
    nx_, ny_ = -(mc * cxz - b * cyz) / det, -(ma * cyz - b * cxz) / det
    inv = 1.0 / np.sqrt(1.0 + nx_ * nx_ + ny_ * ny_)
    inv[~ok] = np.nan
    np.multiply(nx_, inv, out=out[..., 0])
    np.multiply(ny_, inv, out=out[..., 1])
    out[..., 2] = inv
    return ok


def _general(zp: np.ndarray, mp: np.ndarray, pts: tuple[np.ndarray, np.ndarray], pad: tuple[int, int],
             offsets: np.ndarray, pitch: tuple[float, float], k: Optional[int],
             solve: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Per point (rows, cols of the unpadded grid): covariance of the first k valid candidates, solved."""
    hy, hx = pad
    r, c = pts[0] + hy, pts[1] + hx
    zc = zp[r, c]
    count = np.zeros(r.size, dtype=np.int32)
    used = []
    for di, dj in offsets:
        w = mp[r + dj, c + di]
        if k is not None:
            w &= count < k
        count += w
        if w.any():
            used.append((di * pitch[0], dj * pitch[1], w, np.where(w, zp[r + dj, c + di] - zc, 0.0)))
    n = np.maximum(count, 1).astype(np.float64)
    mx = sum(x * w for x, _, w, _ in used) / n
    my = sum(y * w for _, y, w, _ in used) / n
    mz = sum(d for _, _, _, d in used) / n
    cov = np.zeros((r.size, 3, 3))
    for x, y, w, d in used:
        e = np.stack([(x - mx) * w, (y - my) * w, np.where(w, d - mz, 0.0)], axis=1)
        cov += e[:, :, None] * e[:, None, :]
    ok = count >= (3 if k is None else k)
    normals, good = solve(cov[ok], count[ok])
    out = np.full((r.size, 3), np.nan)
    idx = np.flatnonzero(ok)[good]
    out[idx] = normals[good]
    valid = np.zeros(r.size, dtype=bool)
    valid[idx] = True
    return out, valid


def solve_tls(cov: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest-eigenvalue eigenvectors of covariances ``(m, 3, 3)``, oriented to +z."""
    w, v = np.linalg.eigh(cov)  # ascending eigenvalues
    normals = v[:, :, 0]
    ok = w[:, 1] > 1e-10 * w[:, 2]  # a second zero eigenvalue: collinear neighbours, no plane
    return np.where(normals[:, 2:3] < 0, -normals, normals), ok


def _padded(z: np.ndarray, mask: np.ndarray, hy: int, hx: int, rows: Optional[np.ndarray]
            ) -> tuple[np.ndarray, np.ndarray, Optional[np.ndarray]]:
    """Heights (0 where invalid) and mask padded by ``hy`` rows and ``hx`` columns, and the rows to fit.

    For a subsample of rows (the tie range's) only each row's window of 2·hy + 1 rows is copied, one
    window after another: row j of the subsample is then row j·(2hy + 1) + hy of the compact map, whose
    neighbours within ±hy are those of the map (zero-padded past its edges), without a copy of the
    whole map per call.
    """
    if rows is None or len(rows) * (2 * hy + 1) >= z.shape[0]:
        zp = np.pad(np.where(mask, z, 0.0), ((hy, hy), (hx, hx)))
        return zp, np.pad(mask, ((hy, hy), (hx, hx))), rows
    src = np.asarray(rows)[:, None] + np.arange(-hy, hy + 1)[None, :]
    inside = (src >= 0) & (src < z.shape[0])
    src = np.clip(src, 0, z.shape[0] - 1).ravel()
    keep = mask[src] & inside.reshape(-1, 1)
    zc = np.where(keep, z[src], 0.0)
    compact = np.arange(len(rows)) * (2 * hy + 1) + hy  # each window's centre row
    return np.pad(zc, ((hy, hy), (hx, hx))), np.pad(keep, ((hy, hy), (hx, hx))), compact


def local_fits(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float], offsets: np.ndarray, k: Optional[int],
               solve: Callable, fast: Optional[Callable[..., np.ndarray]] = None, rows: Optional[np.ndarray] = None,
               progress: Optional[ProgressCallback] = None, label: str = "") -> tuple[np.ndarray, np.ndarray]:
    """Normals of local fits over ``offsets`` (module docstring): ``(normals (m, nx, 3), valid (m, nx))``.

    ``fast(zp, mp, rows, pad, nx, pitch, out) -> ok``: the closed-form path of a band (padded
    heights and mask, the band's rows, the padding, the width, the pitch, the band's output
    normals); points it leaves out go to the general path. None: general path everywhere.
    ``rows``: compute these rows only (m = len(rows)); None: every row (m = ny).
    """
    ny, nx = z.shape
    hx, hy = int(np.abs(offsets[:, 0]).max()), int(np.abs(offsets[:, 1]).max())
    zp, mp, rows = _padded(z, mask, hy, hx, rows)
    m = ny if rows is None else len(rows)
    normals = np.empty((m, nx, 3))  # every point is written below (NaN where no normal)
    valid = np.zeros((m, nx), dtype=bool)
    for b0 in range(0, m, BAND_ROWS):
        b1 = min(m, b0 + BAND_ROWS)
        band = slice(b0, b1) if rows is None else np.asarray(rows[b0:b1])
        centre = mp[_shift(band, hy), hx:hx + nx]
        if fast is not None:
            ok = fast(zp, mp, band, (hy, hx), nx, pitch, normals[b0:b1])
            valid[b0:b1] = ok
            todo = centre & ~ok
        else:
            normals[b0:b1] = np.nan
            todo = centre
        br, bc = np.nonzero(todo)
        src = (br + b0) if rows is None else np.asarray(rows)[b0 + br]
        for s in range(0, br.size, CHUNK_POINTS):
            n_gen, ok_gen = _general(zp, mp, (src[s:s + CHUNK_POINTS], bc[s:s + CHUNK_POINTS]), (hy, hx), offsets,
                                     pitch, k, solve)
            normals[b0 + br[s:s + CHUNK_POINTS], bc[s:s + CHUNK_POINTS]] = n_gen
            valid[b0 + br[s:s + CHUNK_POINTS], bc[s:s + CHUNK_POINTS]] = ok_gen
        report(progress, b1 / m, f"{label}: rows {b1}/{m}")
    return normals, valid


#: The most neighbours a stencil may have (``roughness --k`` is bounded the same).
MAX_K = 64


def check_k(pitch: tuple[float, float], k: int) -> int:
    """``k`` as an int, or the error for ``k < 3`` or k nearest points on one line."""
    if int(k) != k or k < 3:
        raise UrushiInputError(f"--k {k}: that many neighbours cannot define a plane; use --k 3 or more (default 6)")
    k = int(k)
    if not stencil_is_planar(neighbour_offsets(pitch, k), pitch):
        # Very unequal pitches put ~2·dy/dx points on the dx line before any other: past the
        # --k bound no k helps (a pitch ratio of 108 needed more than 110), so say that instead.
        need = next((n for n in range(k + 1, MAX_K + 1) if stencil_is_planar(neighbour_offsets(pitch, n), pitch)),
                    None)
        remedy = f"use --k {need} or more, or --normals gradient" if need else "use --normals gradient"
        raise UrushiInputError(
            f"normals: with pitch dx = {pitch[0]:.3g} m, dy = {pitch[1]:.3g} m the {k} nearest points lie on one "
            f"line, so no plane fits; {remedy}")
    return k


def pca_normals(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float], k: int = 6,
                progress: Optional[ProgressCallback] = None, candidates: Optional[np.ndarray] = None,
                rows: Optional[np.ndarray] = None) -> tuple[np.ndarray, np.ndarray]:
    """Normals by PCA of the k nearest valid neighbours (module docstring).

    Parameters
    ----------
    z, mask
        Heights (metres) and valid points, ``(ny, nx)``.
    pitch
        ``(dx, dy)`` in metres.
    k
        Neighbours, the query point included (default 6, as ``pcnormals``).
    candidates
        Candidate order (default :func:`neighbour_offsets` of 4k): a :func:`tie_choices` order.
    rows
        Compute these rows only (the tie range's subsample).

    Raises
    ------
    UrushiInputError
        ``k < 3``, or a pitch so anisotropic that the k nearest points lie on one line.
    """
    k = check_k(pitch, k)
    if candidates is None:  # candidates beyond the first k replace neighbours missing at borders or drop-outs
        candidates = neighbour_offsets(pitch, max(4 * k, k + 16))
    fast = functools.partial(_fast_band, stencil=candidates[:k])
    return local_fits(z, mask, pitch, candidates, k, solve_tls, fast=fast, rows=rows, progress=progress,
                      label=f"pca normals (k={k})")
