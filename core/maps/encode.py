"""What each map holds: m from R (:data:`M_FROM_R`), Cycles' Roughness input (:data:`ROUGHNESS_INPUT`),
and the tangent-space encoding of normals.

m from R
    ``calibration``: eq. 13, m = c0 + c1·R, with the user's calibration or the paper's
    (:func:`~..calibration.load.load_calibration`); m below :data:`M_FLOOR` (eq. 13 goes
    negative for R < −c0/c1, 0.028 with the paper's line) is raised to it and counted.
    ``geometric``: the m whose Beckmann distribution has the R map's spread, R² = E[sin²θ]
    (no optics, only the geometry: what the scanned relief itself does to a highlight, the
    check of docs/maps.md). Beckmann slopes per unit projected area are Gaussian with
    E[tan²θ] = m², so t = tan²θ is exponential with mean m² and
    E[sin²θ] = E[t/(1+t)] = 1 − x·eˣ·E₁(x), x = 1/m² (≈ m² − 2m⁴ for small m).
Roughness input
    ``cook-torrance``: √m (Cycles' Beckmann α = r², α = m; docs/design.md);
    ``principled``: √(k·m), k from :func:`~..optics.ggx_match.ggx_alpha_for_beckmann`
    (≈ 1.20; interpolated in ln m from a table: k varies by < 0.1 % between neighbours), α ≤ 1.
Normals
    Tangent space, OpenGL (+Y) convention, as Blender's Normal Map node reads it: RGB =
    (n·T, n·B, n·N)/2 + ½ with T the texture's +u (the scan's +x), B its +v (the scan's +y)
    and N the surface normal (the scan's +z).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
from scipy import special

from ..util.errors import UrushiInputError

#: Smallest m a map holds (the valid range of Beckmann m starts here; docs/design.md).
M_FLOOR = 1e-5
#: Above this x = 1/m² (m < 0.038) the asymptotic series Σ (−1)ⁿ⁻¹ (n−1)!/xⁿ, six terms, is used (next term
#: 5040/x⁷: 4e-14 relative); below it the closed form, which loses only log10(x) < 3 digits to the subtraction.
_SERIES_X = 700.0


def beckmann_sin2(m: np.ndarray) -> np.ndarray:
    """E[sin²θ] of Beckmann microfacet normals of roughness ``m`` (module docstring), float64.

    Examples
    --------
    >>> round(float(beckmann_sin2(np.array(0.05))), 8)   # m² − 2m⁴ + 6m⁶ − …
    0.00248759
    """
    m = np.asarray(m, dtype=np.float64)
    x = 1.0 / (m * m)
    small = x > _SERIES_X
    xs = np.where(small, 1.0, x)
    exact = 1.0 - xs * np.exp(xs) * special.exp1(xs)
    y = 1.0 / np.where(small, x, _SERIES_X)
    series = y * (1.0 - y * (2.0 - y * (6.0 - y * (24.0 - y * (120.0 - y * 720.0)))))
    return np.where(small, series, exact)


_TABLE_M = np.geomspace(M_FLOOR, 1.0, 1201)
_TABLE_R = np.sqrt(beckmann_sin2(_TABLE_M))
_TABLE_SLOPE = np.gradient(np.log(_TABLE_R), np.log(_TABLE_M))  #: d ln R / d ln m (1 for small m)


def m_geometric(R: np.ndarray) -> np.ndarray:
    """The Beckmann m whose E[sin²θ] is R² (inverse of :func:`beckmann_sin2`): log-log interpolation, then
    one Newton step in ln m (relative error < 1e-9 from m = 1e-5 to 1).

    Examples
    --------
    >>> round(float(m_geometric(np.sqrt(beckmann_sin2(np.array(0.02))))), 6)
    0.02
    """
    R = np.asarray(R, dtype=np.float64)
    lo, hi = _TABLE_R[0], _TABLE_R[-1]
    logR = np.log(np.clip(R, lo, hi))
    logm = np.interp(logR, np.log(_TABLE_R), np.log(_TABLE_M))
    slope = np.interp(logm, np.log(_TABLE_M), _TABLE_SLOPE)
    logm += (logR - 0.5 * np.log(beckmann_sin2(np.exp(logm)))) / slope
    return np.exp(logm)


@dataclass(frozen=True)
class MFromR:
    """One way from an R map to an m map: (R map, calibration) → m map (before the floor)."""

    run: Callable[[np.ndarray, Optional[object]], np.ndarray]
    uses_calibration: bool
    about: str


#: R → m by name (the CLI's ``--m-from``).
M_FROM_R: dict[str, MFromR] = {
    "calibration": MFromR(lambda R, cal: cal.c0 + cal.c1 * R, True, "eq. 13, m = c0 + c1 R (the calibration)"),
    "geometric": MFromR(lambda R, cal: m_geometric(R), False,
                        "Beckmann m with the same spread of normals, R^2 = E[sin^2 theta]"),
}


def m_from_method(name: str) -> MFromR:
    """The :data:`M_FROM_R` entry ``name``, or a one-line error naming the choices."""
    try:
        return M_FROM_R[name]
    except KeyError:
        raise UrushiInputError(f"--m-from {name!r} unknown; use one of {', '.join(M_FROM_R)}") from None


def m_map(R: np.ndarray, method: str, calibration: object = None, coat_m: float = 0.0) -> tuple[np.ndarray, int]:
    """The m map of an R map by ``method`` (:data:`M_FROM_R`), floored at :data:`M_FLOOR`; and how many
    points the floor raised.

    ``coat_m``: roughness below the scan's pitch (a coating the scanner cannot resolve), added in
    quadrature: Beckmann slopes are Gaussian, and independent slopes add their variances, m² = m_R² + m_c².
    """
    m = np.asarray(m_from_method(method).run(R, calibration), dtype=np.float64)
    if coat_m:
        m = np.sqrt(np.maximum(m, 0.0) ** 2 + float(coat_m) ** 2)
    low = ~(m >= M_FLOOR)
    return np.where(low, M_FLOOR, np.minimum(m, 1.0)), int(np.count_nonzero(low))


def _principled(m: np.ndarray) -> np.ndarray:
    from ..optics.ggx_match import ggx_alpha_for_beckmann

    lo, hi = float(m.min()), float(m.max())
    grid = np.geomspace(lo, hi, 17) if hi > lo * 1.0001 else np.array([lo])
    k = np.array([ggx_alpha_for_beckmann(float(g))[0] / g for g in grid])
    kmap = np.interp(np.log(m), np.log(grid), k) if grid.size > 1 else np.full(m.shape, k[0])
    return np.sqrt(np.minimum(kmap * m, 1.0))


#: Builder → (m map → the Roughness input of its BSDF); the names of addon.materials.BUILDERS.
ROUGHNESS_INPUT: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "cook-torrance": np.sqrt,
    "principled": _principled,
}


def check_builder(builder: str) -> str:
    """``builder`` if :data:`ROUGHNESS_INPUT` has it, else a one-line error naming the choices."""
    if builder not in ROUGHNESS_INPUT:
        raise UrushiInputError(f"--builder {builder!r} unknown; use one of {', '.join(ROUGHNESS_INPUT)}")
    return builder


def roughness_map(m: np.ndarray, builder: str) -> np.ndarray:
    """Cycles' Roughness input for ``builder`` at every point of the m map (module docstring)."""
    return ROUGHNESS_INPUT[check_builder(builder)](np.asarray(m, dtype=np.float64))


def encode_normals(normals: np.ndarray) -> np.ndarray:
    """Tangent-space RGB (module docstring) of ``(…, 3)`` unit normals in the scan's frame.

    Examples
    --------
    >>> encode_normals(np.array([0.0, 0.0, 1.0])).tolist()
    [0.5, 0.5, 1.0]
    """
    return 0.5 * np.asarray(normals, dtype=np.float64) + 0.5


def decode_normals(rgb: np.ndarray) -> np.ndarray:
    """Unit normals of tangent-space RGB (the inverse of :func:`encode_normals`, renormalized)."""
    n = 2.0 * np.asarray(rgb, dtype=np.float64)[..., :3] - 1.0
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def check_positive_length(value_m: float, flag: str) -> float:
    """``value_m`` if it is a positive finite length, else a one-line error naming ``flag``."""
    if not (math.isfinite(value_m) and value_m > 0):
        raise UrushiInputError(f"{flag}: need a positive length")
    return value_m
