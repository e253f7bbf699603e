"""Scale separation of a field of unit normals with a window W (issue 19, "Texture maps").

Normals that vary over more than W go into the **normal map** (mesoscale); the spread of the
normals *within* W goes into the **R map** (microscale). With a box window of W × W points:

* n̄(x) = normalized box mean of the normals around x — the mesoscale normal (eqs. 2–3 of
  the paper, applied to the window instead of the whole scan);
* e(x) = box mean of (nᵢ − n̄)(nᵢ − n̄)ᵀ, and C(x) = [u v]ᵀ e [u v] in the tangent basis of
  n̄(x) (u along the scan's +x); R_micro(x)² = trace C = mean |nᵢ × n̄|² (eq. 7 in the window),
  R_u, R_v and the angle of R_u from its eigenvalues (as :func:`~..heightmap.statistics.spread`).

**Conservation.** Over a periodic tile, the mean of the local variances plus the variance of
the local means is the total variance, exactly, for any normalized window (the law of total
variance for a sliding box): R_total² = R_meso² + R_micro², R_micro² the mean of R_micro(x)²,
up to the curvature of the sphere (the component of nᵢ − n̄ along n̄ is of second order, so
the defect is of order R² relative: 0.3 % at R = 0.05). A truncated window at a non-periodic
scan's border breaks the identity slightly; :attr:`Separation.conservation_defect` says by how
much. W itself is therefore chosen by what the R map is used for (docs/maps.md): the default is
the paper's moving-average base window (51 points at 2 µm, 102 µm), so that the R map holds the
spread the paper's R measures and eq. 13 applies to it.

**Numerics.** Cancellation-free as :func:`spread`: the moments are box means of dᵢ = nᵢ − p
about the scan's mean normal p, so every term has the size of the spread; float64 throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from ..heightmap.statistics import spread
from ..util.errors import UrushiInputError
from ..util.results import ResultMixin

#: The paper's moving-average base window (§3.2, Urushi's ``paper`` recipe): 51 points at 2 µm.
DEFAULT_WINDOW_M = 51 * 2e-6


def window_points(window_m: float, pitch: tuple[float, float]) -> tuple[int, int]:
    """The odd number of points (wx, wy) nearest to ``window_m`` along x and y, at least 3.

    Examples
    --------
    >>> window_points(102e-6, (2e-6, 2e-6))
    (51, 51)
    """
    if not (math.isfinite(window_m) and window_m > 0):
        raise UrushiInputError(f"--window-um {window_m * 1e6:g}: the window must be a positive length")
    return tuple(max(3, 2 * int(round((window_m / p - 1.0) / 2.0)) + 1) for p in pitch)  # type: ignore[return-value]


def _array_field():
    return field(default=None, metadata={"json": False}, repr=False)


@dataclass(frozen=True)
class Separation(ResultMixin):
    """Mesoscale normals and microscale spread of a normal field (module docstring).

    Arrays (not in ``to_dict()``) are ``(ny, nx)`` or ``(ny, nx, 3)``, row j = y = j·dy.
    """

    window_points: tuple[int, int]   #: (wx, wy), odd
    window_m: tuple[float, float]    #: (wx·dx, wy·dy), metres
    wrap: bool                       #: windows wrap around the edges (a tileable map)
    R_total: float                   #: R of all normals about their mean (eq. 7)
    R_meso: float                    #: R of the mesoscale normals n̄(x) about their mean
    R_micro: float                   #: √(mean R_micro(x)²): the RMS spread within W
    conservation_defect: float       #: (R_meso² + R_micro²) / R_total² − 1
    meso_normals: np.ndarray = _array_field()   #: (ny, nx, 3) unit normals n̄(x): the normal map
    R_map: np.ndarray = _array_field()          #: R_micro(x) = √trace C(x)
    R_u_map: np.ndarray = _array_field()        #: √λ1 of C(x)
    R_v_map: np.ndarray = _array_field()        #: √λ2 of C(x)
    angle_map_deg: np.ndarray = _array_field()  #: direction of R_u from u (the scan's +x), [0°, 180°)


def _box(values: np.ndarray, size: tuple[int, int], wrap: bool) -> np.ndarray:
    return ndimage.uniform_filter(values, size=(size[1], size[0]), mode="wrap" if wrap else "constant", cval=0.0)


def _tangent_moments(meso: np.ndarray, e: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(caa, cbb, cab) of the 3 × 3 moments ``e`` in the tangent basis (u, v) of each ``meso`` normal."""
    nx_, ny_, nz_ = meso[..., 0], meso[..., 1], meso[..., 2]
    # u = x̂ − (x̂·n) n, normalized (|n_x| < 1 on any surface a scanner sees); v = n × u
    u = np.stack([1.0 - nx_ * nx_, -nx_ * ny_, -nx_ * nz_], axis=-1)
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    v = np.cross(meso, u)

    def quad(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return sum(a[..., i] * b[..., j] * e[_KEY[min(i, j), max(i, j)]] for i in range(3) for j in range(3))

    return quad(u, u), quad(v, v), quad(u, v)


_KEY = {(i, j): f"{i}{j}" for i in range(3) for j in range(i, 3)}


def separate(normals: np.ndarray, valid: np.ndarray, pitch: tuple[float, float],
             window_m: float = DEFAULT_WINDOW_M, wrap: bool = False) -> Separation:
    """Split unit normals into mesoscale normals and the microscale spread within ``window_m``.

    Parameters
    ----------
    normals
        ``(ny, nx, 3)`` unit normals oriented to +z (NaN where ``valid`` is False).
    valid
        ``(ny, nx)`` points whose normal counts.
    pitch
        ``(dx, dy)`` in metres.
    window_m
        Window W in metres (an odd number of points per axis, :func:`window_points`).
    wrap
        The field is one period of a repeating tile: windows wrap around its edges.

    Returns
    -------
    Separation
        Mesoscale normals and R_micro, R_u, R_v, angle maps at every point (points without a
        valid normal get the values of their window), and the conservation of R².

    Raises
    ------
    UrushiInputError
        A window that holds no valid normal (a hole larger than W).

    Examples
    --------
    >>> from urushi.core.synthetic.surfaces import random_surface
    >>> s = random_surface((64, 64), (2e-6, 2e-6), target_R=0.05, correlation_length=6e-6)
    >>> sep = separate(s.normals, s.mask, s.pitch, 30e-6, wrap=True)
    >>> abs(sep.conservation_defect) < 0.01, round(sep.R_total, 3)
    (True, 0.05)
    """
    size = window_points(window_m, pitch)
    if size[0] > normals.shape[1] or size[1] > normals.shape[0]:
        raise UrushiInputError(f"--window-um {window_m * 1e6:g}: {size[0]} x {size[1]} points is larger than the "
                               f"{normals.shape[1]} x {normals.shape[0]} scan; use a smaller window")
    whole = spread(normals, valid, unit=True)
    p = np.asarray(whole.n0)
    w = valid.astype(np.float64)
    d = np.where(valid[..., None], normals - p, 0.0)
    count = _box(w, size, wrap)
    if not np.all(count > 0.5 / (size[0] * size[1])):
        raise UrushiInputError(f"maps: a hole in the scan is larger than the {window_m * 1e6:g} um window; "
                               "use a larger --window-um or --crop the hole away")
    dbar = np.stack([_box(d[..., i], size, wrap) for i in range(3)], axis=-1) / count[..., None]
    e = {key: _box(d[..., i] * d[..., j], size, wrap) / count for (i, j), key in _KEY.items()}
    mean = p + dbar
    meso = mean / np.linalg.norm(mean, axis=-1, keepdims=True)
    q = meso - p
    for (i, j), key in _KEY.items():  # moments about n̄(x): E − q d̄ᵀ − d̄ qᵀ + q qᵀ, no cancellation
        e[key] = e[key] - q[..., i] * dbar[..., j] - dbar[..., i] * q[..., j] + q[..., i] * q[..., j]
    caa, cbb, cab = _tangent_moments(meso, e)
    J = np.maximum(caa + cbb, 0.0)
    half = np.hypot(0.5 * (caa - cbb), cab)
    lam1 = 0.5 * J + half
    R_meso = spread(meso, valid, unit=True).R
    R_micro = math.sqrt(float(J[valid].mean()))
    return Separation(
        window_points=size, window_m=(size[0] * pitch[0], size[1] * pitch[1]), wrap=wrap,
        R_total=whole.R, R_meso=R_meso, R_micro=R_micro,
        conservation_defect=(R_meso ** 2 + R_micro ** 2) / whole.R ** 2 - 1.0 if whole.R > 0 else 0.0,
        meso_normals=meso, R_map=np.sqrt(J), R_u_map=np.sqrt(lam1), R_v_map=np.sqrt(np.maximum(J - lam1, 0.0)),
        angle_map_deg=np.degrees(0.5 * np.arctan2(2.0 * cab, caa - cbb)) % 180.0)
