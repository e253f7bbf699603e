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
from scipy import ndimage

from ..util.errors import UrushiInputError
from .normals import central_slopes


@dataclass(frozen=True)
class Spread:
    """Spread of a set of unit normals about their mean direction."""

    R: float                              #: √J, eq. 7
    J: float                              #: mean sin²θᵢ
    n0: tuple[float, float, float]        #: normalized mean normal, eqs. 2–3
    n: int                                #: number of normals


def spread(normals: np.ndarray) -> Spread:
    """R = √J of unit normals ``(N, 3)`` about their normalized mean n0 (eqs. 2, 3, 7).

    Normals are renormalized first (eq. 3 requires ‖nᵢ‖ = 1). n0 is the normalized vector
    mean, as in the paper (eq. 2 with eq. 3) and Gwyddion's facet analysis; orient the
    normals consistently (+z) before calling, because the mean depends on their sign.
    """
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    if n.shape[0] == 0:
        raise UrushiInputError("roughness: no valid normal to average; check the mask, the crop and the detrend border")
    x, y, z = n[:, 0], n[:, 1], n[:, 2]
    inv = 1.0 / np.sqrt(x * x + y * y + z * z)
    x, y, z = x * inv, y * inv, z * inv
    total = np.array([x.sum(), y.sum(), z.sum()])
    length = float(np.linalg.norm(total))
    if not length > 0:
        raise UrushiInputError("roughness: the normals cancel (no mean direction); orient them to one hemisphere")
    n0 = total / length
    # |nᵢ × n0|² = sin²θᵢ, component by component (np.cross is slow on millions of rows).
    cx = y * n0[2] - z * n0[1]
    cy = z * n0[0] - x * n0[2]
    cz = x * n0[1] - y * n0[0]
    J = float(np.mean(cx * cx + cy * cy + cz * cz))
    return Spread(R=math.sqrt(J), J=J, n0=(float(n0[0]), float(n0[1]), float(n0[2])), n=int(n.shape[0]))


def tilt_deg(n0: tuple[float, float, float]) -> tuple[float, float]:
    """Angle of ``n0`` from +z and its azimuth from +x towards +y, degrees (from components)."""
    x, y, z = n0
    return math.degrees(math.atan2(math.hypot(x, y), z)), math.degrees(math.atan2(y, x)) % 360.0


def height_stats(deviation: np.ndarray, mask: np.ndarray) -> tuple[float, float]:
    """(Sq, Sa): RMS and mean absolute deviation from the mean over valid points, metres."""
    d = deviation[mask]
    d = d - d.mean()
    return float(np.sqrt(np.mean(d * d))), float(np.mean(np.abs(d)))


def _sdq_central(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float],
                 slopes: Optional[tuple[np.ndarray, np.ndarray]]) -> float:
    zx, zy = central_slopes(z, mask, pitch) if slopes is None else slopes
    ok = mask & np.isfinite(zx) & np.isfinite(zy)
    if not ok.any():
        return float("nan")
    return float(np.sqrt(np.mean(zx[ok] ** 2 + zy[ok] ** 2)))


def _sdq_forward(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float],
                 slopes: Optional[tuple[np.ndarray, np.ndarray]]) -> float:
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


def sdq(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float], differences: str = "central",
        slopes: Optional[tuple[np.ndarray, np.ndarray]] = None) -> float:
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
    slopes
        Precomputed central slopes ``(z_x, z_y)`` (central only).

    Examples
    --------
    >>> z = np.tile(np.arange(4.0), (4, 1)) * 1e-6
    >>> sdq(z, np.ones((4, 4), bool), (1e-6, 1e-6), "forward")  # 12 unit steps over 16 points
    0.8660254037844386
    """
    if differences not in SDQ_METHODS:
        raise UrushiInputError(f"--sdq-differences {differences!r} unknown; use {' or '.join(SDQ_METHODS)}")
    return SDQ_METHODS[differences][0](z, mask, pitch, slopes)


def _quadratic_residual_filters() -> np.ndarray:
    """Orthonormal 3 × 3 filters spanning what a local quadratic cannot fit (3 of them)."""
    y, x = np.mgrid[-1:2, -1:2]
    x, y = x.ravel().astype(float), y.ravel().astype(float)
    basis = np.stack([np.ones(9), x, y, x * x, x * y, y * y], axis=1)
    q, _ = np.linalg.qr(basis, mode="complete")
    return q[:, 6:].T.reshape(3, 3, 3)


def noise_sigma_from_residuals(z: np.ndarray, mask: np.ndarray) -> tuple[float, int]:
    """Height noise σz from the residuals of local quadratic fits over 3 × 3 points.

    A full quadratic (6 coefficients) fitted to 9 points leaves 3 degrees of freedom, so
    for white noise E[RSS] = 3σz², while smooth relief leaks in only through third and
    higher derivatives. Relief that is itself white at the pitch scale cannot be told from
    noise: the estimate is an upper bound of the instrument noise.

    Returns
    -------
    (sigma, n)
        σz in the units of ``z`` and the number of 3 × 3 neighbourhoods used.
    """
    full = ndimage.binary_erosion(mask, structure=np.ones((3, 3), bool), border_value=0)
    n = int(np.count_nonzero(full))
    if n == 0:
        return float("nan"), 0
    zf = np.where(mask, z, 0.0)
    rss = np.zeros(z.shape)
    for f in _quadratic_residual_filters():
        r = ndimage.correlate(zf, f, mode="constant", cval=0.0)
        rss += r * r
    return float(np.sqrt(np.mean(rss[full]) / 3.0)), n
