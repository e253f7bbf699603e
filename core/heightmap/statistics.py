"""Statistics of normals and heights: R (paper eqs. 1–7), Sdq, Sq, Sa, and the noise floor.

R is computed without cancellation. J = 1 − n0ᵀTn0 (eq. 5) subtracts a number close to 1
from 1 and would lose half the digits (R ~ 1e-8 at best); eq. 7 says the same J is the
mean of sin²θᵢ, the squared length of the component of nᵢ perpendicular to n0, and
|nᵢ × n0| is exactly that length, accurate to rounding even for tiny angles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from ..util.errors import UrushiInputError
from .normals import band_slopes, central_slopes, slopes_to_normals
from .pca import BAND_ROWS


@dataclass(frozen=True)
class Spread:
    """Spread of a set of unit normals about their mean direction, in total and per tangent axis."""

    R: float                              #: √J, eq. 7; R² = R_u² + R_v²
    J: float                              #: mean sin²θᵢ
    n0: tuple[float, float, float]        #: normalized mean normal, eqs. 2–3
    n: int                                #: number of normals
    R_u: float = 0.0                      #: √λ1 of the tangent second moments (largest spread)
    R_v: float = 0.0                      #: √λ2 (smallest spread)
    angle_deg: float = 0.0                #: direction of R_u from the projected +x axis, [0°, 180°)


#: Rows of normals handled at once by :func:`spread` (bounds its temporaries).
SPREAD_ROWS = 128


def _chunks(normals: np.ndarray, used: Optional[np.ndarray], unit: bool):
    """Normals ``(m, 3)`` chunk by chunk: rows of an ``(N, 3)`` list or the ``used`` points of a map."""
    if used is None:
        flat = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
        blocks = (flat[s:s + (1 << 18)] for s in range(0, flat.shape[0], 1 << 18))
    else:
        blocks = (_used(normals[r:r + SPREAD_ROWS], used[r:r + SPREAD_ROWS])
                  for r in range(0, used.shape[0], SPREAD_ROWS))
    for b in blocks:
        if b.shape[0]:
            yield b if unit else b / np.sqrt(np.einsum("ij,ij->i", b, b))[:, None]  # eq. 3: |n_i| = 1


def _used(normals: np.ndarray, used: np.ndarray) -> np.ndarray:
    """The used normals of a band as ``(m, 3)``: a view when every point is used (no gather)."""
    return normals.reshape(-1, 3) if used.all() else normals[used]


def tangent_basis(n0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal (u, v) ⟂ n0: u along the scan's +x projected onto the tangent plane, v = n0 × u."""
    axis = np.array([1.0, 0.0, 0.0]) if abs(n0[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = axis - (axis @ n0) * n0
    u /= np.linalg.norm(u)
    return u, np.cross(n0, u)


def spread(normals: np.ndarray, used: Optional[np.ndarray] = None, unit: bool = False) -> Spread:
    """R = √J of unit normals about their normalized mean n0 (eqs. 2, 3, 7), and its anisotropy.

    Normals are renormalized first (eq. 3 requires ‖nᵢ‖ = 1) unless ``unit`` says they
    already are (Urushi's estimators return unit normals). n0 is the normalized vector mean,
    as in the paper (eq. 2 with eq. 3) and Gwyddion's facet analysis; orient the normals
    consistently (+z) before calling, because the mean depends on their sign.

    With (u, v) the tangent basis of n0 (:func:`tangent_basis`), aᵢ = nᵢ·u, bᵢ = nᵢ·v and
    C = mean [aᵢ bᵢ]ᵀ[aᵢ bᵢ]: J = trace C = mean (aᵢ² + bᵢ²) = mean |nᵢ × n0|² = mean sin²θᵢ
    (eq. 7); the eigenvalues λ1 ≥ λ2 of C give R_u = √λ1, R_v = √λ2 (R² = R_u² + R_v²) and the
    angle of R_u's axis from u (issue 19). One pass, cancellation-free: the moments are
    accumulated about a provisional axis p (the mean normal of the first chunk) as
    dᵢ = nᵢ − p, and C = Uᵀ[mean ddᵀ − q d̄ᵀ − d̄ qᵀ + qqᵀ]U with q = n0 − p, U = [u v] — every
    term is of the size of the spread (never 1 − a number close to 1, eq. 5), so tiny spreads
    keep their digits.

    Parameters
    ----------
    normals
        ``(N, 3)`` normals, or an ``(ny, nx, 3)`` map with ``used`` ``(ny, nx)`` selecting points.
    used
        Points of the map that count (None: all rows of an ``(N, 3)`` list).
    unit
        The normals are unit vectors already: skip renormalizing.

    Examples
    --------
    >>> sp = spread(np.array([[0.1, 0.0, 1.0], [-0.1, 0.0, 1.0], [0.0, 0.05, 1.0], [0.0, -0.05, 1.0]]))
    >>> round(sp.R_u / sp.R_v, 3), sp.angle_deg
    (1.993, 0.0)
    """
    moments = SpreadMoments()
    for b in _chunks(normals, used, unit):
        moments.add(b)
    return moments.result()


class SpreadMoments:
    """Running moments of unit normals for :func:`spread`: add ``(m, 3)`` chunks, then :meth:`result`.

    The moments are taken about a provisional axis p, the mean normal of the first chunk
    (the cancellation-free accumulation of :func:`spread`), so a banded pass over a map
    (:func:`band_statistics`) gives the same R as one call over all its normals.
    """

    def __init__(self) -> None:
        self.p: Optional[np.ndarray] = None
        self.count = 0
        self.dsum, self.dd = np.zeros(3), np.zeros((3, 3))

    def add(self, b: np.ndarray) -> None:
        """Accumulate the unit normals ``b`` ``(m, 3)``."""
        if not b.shape[0]:
            return
        if self.p is None:
            self.p = b.mean(axis=0)
        d = np.empty((3, b.shape[0]))  # components as rows: the 3 x 3 product runs 2-3x faster than on (m, 3)
        np.subtract(b.T, self.p[:, None], out=d)
        self.dsum += d.sum(axis=1)
        self.dd += np.einsum("ij,kj->ik", d, d)  # not BLAS: its threads stall on a loaded machine
        self.count += b.shape[0]

    def result(self) -> Spread:
        """R, n0 and the anisotropy of everything added (:func:`spread`)."""
        p, count, dsum = self.p, self.count, self.dsum
        if count == 0:
            raise UrushiInputError("roughness: no valid normal to average; check the mask, --crop, --region and the "
                                   "detrend border")
        total = p + dsum / count  # the mean normal (eq. 2)
        length = float(np.linalg.norm(total))
        if not length > 0:
            raise UrushiInputError("roughness: the normals cancel (no mean direction); orient them to one hemisphere")
        n0 = total / length
        u, v = tangent_basis(n0)
        q, dbar = n0 - p, dsum / count
        e = self.dd / count - np.outer(q, dbar) - np.outer(dbar, q) + np.outer(q, q)  # mean (n - n0)(n - n0)'
        uv = np.stack([u, v], axis=1)
        (caa, cab), (_, cbb) = uv.T @ e @ uv
        J = float(caa + cbb)
        half = math.hypot(0.5 * (caa - cbb), cab)
        lam1 = 0.5 * J + half
        lam2 = max(J - lam1, 0.0)  # so that λ1 + λ2 = J exactly: R² = R_u² + R_v²
        angle = 0.5 * math.degrees(math.atan2(2.0 * cab, caa - cbb)) % 180.0
        return Spread(R=math.sqrt(J), J=J, n0=(float(n0[0]), float(n0[1]), float(n0[2])), n=count,
                      R_u=math.sqrt(lam1), R_v=math.sqrt(lam2), angle_deg=angle)


@dataclass(frozen=True)
class BandStatistics:
    """What :func:`band_statistics` returns: the normals it used and the statistics of the region."""

    normals: np.ndarray     #: ``(ny, nx, 3)`` unit normals, NaN where none
    valid: np.ndarray       #: ``(ny, nx)`` points with a normal
    spread: Spread          #: of the normals that are valid and inside
    sdq_central: float      #: central-difference Sdq over inside (NaN when not asked for)
    sq: float               #: RMS height about the mean over inside, metres
    sa: float               #: mean absolute height about that mean, metres


def band_statistics(z: np.ndarray, mask: np.ndarray, inside: np.ndarray, pitch: tuple[float, float],
                    normals: Optional[np.ndarray] = None, valid: Optional[np.ndarray] = None,
                    sdq_central: bool = True) -> BandStatistics:
    """Gradient normals, R, central Sdq, Sq and Sa in one pass over bands of ``BAND_ROWS`` rows (issue 17).

    The same numbers as :func:`spread` (eq. 7) and :func:`sdq` (``central``), and Sq, Sa about the
    mean over ``inside`` (to rounding: only the order of the sums differs), without full-size slope
    maps, reading each row of heights and normals once while it is in the cache.

    Parameters
    ----------
    z, mask
        Detrended heights (metres) and their valid points.
    inside
        The points that count (valid and in the analysis region).
    pitch
        ``(dx, dy)`` in metres.
    normals, valid
        Normals of another estimator and the points that have one; None: central-difference
        (``gradient``) normals are computed band by band and returned.
    sdq_central
        Accumulate the central-difference Sdq (the slopes are computed for it).

    Examples
    --------
    >>> z = 1e-7 * np.sin(np.arange(50)[None, :] / 3.0) * np.ones((70, 1))
    >>> ok = np.ones(z.shape, bool)
    >>> b = band_statistics(z, ok, ok, (1e-6, 1e-6))
    >>> bool(np.isclose(b.spread.R, spread(b.normals, ok, unit=True).R, rtol=1e-12))
    True
    """
    ny = z.shape[0]
    gradient = normals is None
    if gradient:
        normals, valid = np.empty(z.shape + (3,)), np.empty(z.shape, dtype=bool)
    n_inside = int(np.count_nonzero(inside))
    mean = np.sum(z, where=inside) / max(n_inside, 1)  # masked reduction: no gathered copy
    moments, g2_sum, g2_n, abs_sum, sq_sum = SpreadMoments(), 0.0, 0, 0.0, 0.0
    for r0 in range(0, ny, BAND_ROWS):
        rows, ins = slice(r0, min(ny, r0 + BAND_ROWS)), inside[r0:r0 + BAND_ROWS]
        # A band whose points are all valid and inside (most bands of most scans) needs no masks:
        # its slopes are all finite (one-sided only at the map's border).
        full = bool(ins.all()) and bool(mask[rows].all())
        if gradient or sdq_central:
            zx, zy = band_slopes(z, mask, pitch, r0, min(ny, r0 + BAND_ROWS))
            g2 = zx * zx
            g2 += zy * zy  # NaN where either slope is missing
        if gradient:
            band = slopes_to_normals(zx, zy, out=normals[rows], g2=g2)
            if full:
                valid[rows] = True
            else:
                ok = np.isfinite(g2)
                ok &= mask[rows]
                valid[rows] = ok
                band[~ok] = np.nan
        if sdq_central:
            ok_g = None if full else np.isfinite(g2) & ins
            g2_n += g2.size if full else int(np.count_nonzero(ok_g))
            g2_sum += float(g2.sum() if full else np.sum(g2, where=ok_g))  # where= is 5x slower: only if needed
        moments.add(_used(normals[rows], ins if full else valid[rows] & ins))
        d = z[rows] - mean
        if not full:
            d[~ins] = 0.0  # NaN outside the valid points; zeros add nothing to either sum
        sq_sum += float(np.einsum("ij,ij->", d, d))
        abs_sum += float(np.abs(d, out=d).sum())
    sp = moments.result()
    sdq_value = float(np.sqrt(g2_sum / g2_n)) if sdq_central and g2_n else float("nan")
    return BandStatistics(normals=normals, valid=valid, spread=sp, sdq_central=sdq_value,
                          sq=float(np.sqrt(sq_sum / n_inside)), sa=float(abs_sum / n_inside))


#: Blocks per axis of the jackknife behind the anisotropy's standard error.
ANISOTROPY_BLOCKS = 4
#: Most points the jackknife reads (a row subsample beyond that).
ANISOTROPY_SAMPLE_POINTS = 250_000


def _ratio(m: np.ndarray) -> float:
    """R_u/R_v of tangent second moments ``(caa, cbb, cab)`` (sums; the count cancels)."""
    caa, cbb, cab = m
    half = math.hypot(0.5 * (caa - cbb), cab)
    lam2 = 0.5 * (caa + cbb) - half
    return math.sqrt((0.5 * (caa + cbb) + half) / lam2) if lam2 > 0 else math.inf


def anisotropy_stderr(normals: np.ndarray, used: np.ndarray, n0: tuple[float, float, float],
                      blocks: int = ANISOTROPY_BLOCKS, sample_points: int = ANISOTROPY_SAMPLE_POINTS) -> float:
    """Standard error of R_u/R_v by a delete-one-block jackknife over ``blocks`` × ``blocks`` tiles.

    Neighbouring normals are correlated, so a per-point error would be far too small; tiles much
    larger than the correlation length are nearly independent. The tiles split the bounding box
    of the ``used`` points; maps over ``sample_points`` points are read on every s-th row.

    Examples
    --------
    >>> rng = np.random.default_rng(2)
    >>> n = np.dstack([rng.normal(0, 0.05, (80, 80)), rng.normal(0, 0.05, (80, 80)), np.ones((80, 80))])
    >>> n /= np.linalg.norm(n, axis=-1, keepdims=True)
    >>> 0 < anisotropy_stderr(n, np.ones((80, 80), bool), (0.0, 0.0, 1.0)) < 0.05
    True
    """
    rows_any, cols_any = np.flatnonzero(used.any(axis=1)), np.flatnonzero(used.any(axis=0))
    if rows_any.size < blocks or cols_any.size < blocks:
        return math.nan
    u, v = tangent_basis(np.asarray(n0, dtype=np.float64))
    step = max(1, math.ceil(rows_any.size * cols_any.size / sample_points))
    row_edges = np.linspace(rows_any[0], rows_any[-1] + 1, blocks + 1).astype(int)
    col_edges = np.linspace(cols_any[0], cols_any[-1] + 1, blocks + 1).astype(int)
    moments = []
    for r0, r1 in zip(row_edges[:-1], row_edges[1:]):
        for c0, c1 in zip(col_edges[:-1], col_edges[1:]):
            b = normals[r0:r1:step, c0:c1][used[r0:r1:step, c0:c1]]
            a_, b_ = b @ u, b @ v
            # einsum, not BLAS dot: a threaded ddot of a few thousand numbers stalls on a loaded machine
            moments.append((float(np.einsum("i,i->", a_, a_)), float(np.einsum("i,i->", b_, b_)),
                            float(np.einsum("i,i->", a_, b_))))
    moments = np.array(moments)
    total = moments.sum(axis=0)
    leave_out = np.array([_ratio(total - m) for m in moments])
    if not np.all(np.isfinite(leave_out)):
        return math.nan
    count = len(moments)
    return float(math.sqrt((count - 1) / count * np.sum((leave_out - leave_out.mean()) ** 2)))


def tilt_deg(n0: tuple[float, float, float]) -> tuple[float, float]:
    """Angle of ``n0`` from +z and its azimuth from +x towards +y, degrees (from components)."""
    x, y, z = n0
    return math.degrees(math.atan2(math.hypot(x, y), z)), math.degrees(math.atan2(y, x)) % 360.0


def _sdq_central(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float]) -> float:
    zx, zy = central_slopes(z, mask, pitch)
    total, n = 0.0, 0
    for r0 in range(0, zx.shape[0], BAND_ROWS):  # in bands of rows: the temporaries stay in the cache
        band = slice(r0, r0 + BAND_ROWS)
        g2 = zx[band] * zx[band]
        g2 += zy[band] * zy[band]  # NaN where either slope is missing
        ok = np.isfinite(g2)
        ok &= mask[band]
        n += int(np.count_nonzero(ok))
        total += float(np.sum(g2, where=ok))
    return float(np.sqrt(total / n)) if n else float("nan")


def _sdq_forward(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float]) -> float:
    n = int(np.count_nonzero(mask))
    if n == 0:
        return float("nan")
    zero = np.where(mask, z, 0.0)
    total = 0.0
    for axis, h in ((1, pitch[0]), (0, pitch[1])):
        d = np.diff(zero, axis=axis) / h
        both = np.logical_and(mask[:, 1:], mask[:, :-1]) if axis == 1 else np.logical_and(mask[1:], mask[:-1])
        total += float(np.sum(d[both] ** 2))
    return float(np.sqrt(total / n))


#: Sdq methods: name → (function, description recorded in the settings).
SDQ_METHODS: dict[str, tuple[Callable[..., float], str]] = {
    "central": (_sdq_central, "central differences (one-sided next to invalid points) of the detrended heights, "
                              "mean of z_x^2 + z_y^2 over the points"),
    "forward": (_sdq_forward, "forward differences within the region, (sum dx^2 + sum dy^2) / number of points "
                              "(surfalize's Sdq)"),
}


def sdq(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float], differences: str = "central") -> float:
    """ISO 25178-2 RMS gradient Sdq of heights ``z`` over the points of ``mask`` (dimensionless).

    ISO 25178-2 leaves the difference scheme to the implementation; on noisy real scans the
    two differ by up to 2x, because central differences average out noise at the pitch scale.

    Parameters
    ----------
    z, mask
        Heights in metres and the points that count.
    pitch
        ``(dx, dy)`` in metres.
    differences
        ``central`` (default): √⟨z_x² + z_y²⟩ with central differences (one-sided next to an
        invalid point). ``forward``: √((Σ Δx² + Σ Δy²)/N) with forward differences between
        pairs of points inside ``mask`` and N the number of points, as surfalize computes it.

    Examples
    --------
    >>> z = np.tile(np.arange(4.0), (4, 1)) * 1e-6
    >>> sdq(z, np.ones((4, 4), bool), (1e-6, 1e-6), "forward")  # 12 unit steps over 16 points
    0.8660254037844386
    """
    return sdq_method(differences)(z, mask, pitch)


def sdq_method(differences: str) -> Callable[..., float]:
    """The Sdq function named ``differences`` (:data:`SDQ_METHODS`); bad names are refused."""
    if differences not in SDQ_METHODS:
        raise UrushiInputError(f"--sdq-differences {differences!r} unknown; use {' or '.join(SDQ_METHODS)}")
    return SDQ_METHODS[differences][0]


def _quadratic_residual_filters() -> np.ndarray:
    """Orthonormal 3 × 3 filters spanning what a local quadratic cannot fit (3 of them)."""
    y, x = np.mgrid[-1:2, -1:2]
    x, y = x.ravel().astype(float), y.ravel().astype(float)
    basis = np.stack([np.ones(9), x, y, x * x, x * y, y * y], axis=1)
    q, _ = np.linalg.qr(basis, mode="complete")
    return q[:, 6:].T.reshape(3, 3, 3)


#: Most 3 × 3 neighbourhoods the noise estimate evaluates (a row subsample beyond that).
NOISE_SAMPLE_POINTS = 250_000


def noise_sigma_from_residuals(z: np.ndarray, mask: np.ndarray,
                               sample_points: int = NOISE_SAMPLE_POINTS) -> tuple[float, int]:
    """Height noise σz from the residuals of local quadratic fits over 3 × 3 points.

    A full quadratic (6 coefficients) fitted to 9 points leaves 3 degrees of freedom, so
    for white noise E[RSS] = 3σz², while smooth relief leaks in only through third and
    higher derivatives. Relief that is itself white at the pitch scale cannot be told from
    noise: the estimate is an upper bound of the instrument noise. Neighbourhoods count
    when all 9 points are valid; on maps over ``sample_points`` points only every s-th row is
    evaluated (all columns), enough for σz to ~0.3 % (the standard error of a mean of
    ~250k squared residuals of 3 degrees of freedom each).

    Returns
    -------
    (sigma, n)
        σz in the units of ``z`` and the number of 3 × 3 neighbourhoods used.

    Examples
    --------
    >>> z = np.random.default_rng(1).normal(scale=2.0, size=(200, 200))
    >>> round(noise_sigma_from_residuals(z, np.ones(z.shape, bool))[0], 1)
    2.0
    """
    ny, nx = z.shape
    if ny < 3 or nx < 3:
        return float("nan"), 0
    step = max(1, math.ceil((ny - 2) * nx / sample_points))
    rows = np.arange(1, ny - 1, step)
    full = np.ones((rows.size, nx - 2), dtype=bool)
    rss = np.zeros(full.shape)
    filters = _quadratic_residual_filters()
    resid = np.zeros((3,) + full.shape)
    for a in range(3):
        ma = mask[rows + a - 1]  # only the sampled rows are gathered and zero-filled, not the whole map
        za = np.where(ma, z[rows + a - 1], 0.0)
        for b in range(3):
            full &= ma[:, b:b + nx - 2]
            patch = za[:, b:b + nx - 2]
            for f in range(3):
                resid[f] += filters[f, a, b] * patch
    for f in range(3):
        rss += resid[f] * resid[f]
    n = int(np.count_nonzero(full))
    if n == 0:
        return float("nan"), 0
    return float(np.sqrt(np.mean(rss[full]) / 3.0)), n
