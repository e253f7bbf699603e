"""Anisotropic Beckmann distribution: RMS slopes ``m_u``, ``m_v`` along tangent axes rotated by an angle.

The isotropic lobe of the paper (eq. 10, :func:`urushi.core.optics.microfacet.log_beckmann_paper`)
is a Gaussian of the microfacet *slopes* ``s = (h_x/h_z, h_y/h_z)``. Its anisotropic form
stretches that Gaussian along an orthonormal tangent pair (u, v) at ``angle`` from the
sample's +x axis (counter-clockwise seen from above, +z up; Heitz 2014 §5, "stretch
invariance"):

``f = exp(−s_u²/m_u² − s_v²/m_v²) / (m_u m_v cos⁴θ)``  with  ``s_u = cos a · s_x + sin a · s_y``,
``s_v = −sin a · s_x + cos a · s_y``,

which is eq. 10 exactly when ``m_u = m_v = m`` (``s_u² + s_v² = tan²θ``). As in
:mod:`urushi.core.optics.microfacet`, ``*_paper`` has no 1/π (peak ``1/(m_u m_v)``) and
``*_ndf`` is normalized, ``∫ D cos θ dω = 1``. Everything is computed from slope
components (never from ``1 − cos²``), in float64 and in the log domain.
"""

from __future__ import annotations

import math
from typing import Tuple

import numpy as np
from numpy.typing import ArrayLike

from .smith import smith_lambda_beckmann

_LOG_PI = math.log(math.pi)


def _f64(x: ArrayLike) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)


def rotate_slopes(sx: ArrayLike, sy: ArrayLike, angle_rad: float) -> Tuple[np.ndarray, np.ndarray]:
    """Slopes ``(s_u, s_v)`` along the tangent axes u (at ``angle_rad`` from +x) and v = z × u.

    Examples
    --------
    >>> su, sv = rotate_slopes(1.0, 0.0, math.pi / 2)
    >>> round(float(su), 12), round(float(sv), 12)
    (0.0, -1.0)
    """
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    sx, sy = _f64(sx), _f64(sy)
    return c * sx + s * sy, c * sy - s * sx


def log_beckmann_aniso_paper(sx: ArrayLike, sy: ArrayLike, m_u: float, m_v: float,
                             angle_rad: float) -> np.ndarray:
    """Log of the anisotropic Beckmann function (eq. 10 stretched; no 1/π).

    ``log f = −log m_u − log m_v + 2 log(1 + s_x² + s_y²) − s_u²/m_u² − s_v²/m_v²``.

    Parameters
    ----------
    sx, sy
        Slopes ``h_x/h_z``, ``h_y/h_z`` of the half-vector in the sample's frame (+z the mean
        normal, +x the scan's x axis); dimensionless.
    m_u, m_v
        RMS slopes (Beckmann m) along u and v, > 0.
    angle_rad
        Angle of u from +x, radians, counter-clockwise seen from +z.

    Returns
    -------
    ndarray
        ``log f``; its peak (``s = 0``) is ``−log(m_u m_v)``.

    Examples
    --------
    >>> round(float(log_beckmann_aniso_paper(0.0, 0.0, 0.1, 0.1, 0.3)), 9) == round(2 * math.log(10), 9)
    True
    """
    su, sv = rotate_slopes(sx, sy, angle_rad)
    t = _f64(sx) ** 2 + _f64(sy) ** 2
    return -math.log(m_u) - math.log(m_v) + 2.0 * np.log1p(t) - su * su / (m_u * m_u) - sv * sv / (m_v * m_v)


def beckmann_aniso_ndf(sx: ArrayLike, sy: ArrayLike, m_u: float, m_v: float, angle_rad: float) -> np.ndarray:
    """Normalized anisotropic Beckmann NDF (``f/π``, ``∫ D cos θ dω = 1``; Cycles' Beckmann with anisotropy).

    Examples
    --------
    >>> round(float(beckmann_aniso_ndf(0.0, 0.0, 0.2, 0.05, 0.0)) * math.pi * 0.2 * 0.05, 12)
    1.0
    """
    return np.exp(log_beckmann_aniso_paper(sx, sy, m_u, m_v, angle_rad) - _LOG_PI)


def d_log_beckmann_aniso(sx: ArrayLike, sy: ArrayLike, m_u: float, m_v: float,
                         angle_rad: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """∂ log f / ∂(m_u, m_v, angle) of :func:`log_beckmann_aniso_paper` (the same for the NDF).

    ``∂/∂m_u = −1/m_u + 2 s_u²/m_u³``, ``∂/∂m_v = −1/m_v + 2 s_v²/m_v³`` and, since
    ``∂s_u/∂a = s_v`` and ``∂s_v/∂a = −s_u``, ``∂/∂a = 2 s_u s_v (1/m_v² − 1/m_u²)`` (per radian).
    """
    su, sv = rotate_slopes(sx, sy, angle_rad)
    d_u = -1.0 / m_u + 2.0 * su * su / m_u ** 3
    d_v = -1.0 / m_v + 2.0 * sv * sv / m_v ** 3
    d_a = 2.0 * su * sv * (1.0 / (m_v * m_v) - 1.0 / (m_u * m_u))
    return d_u, d_v, d_a


def smith_lambda_beckmann_aniso(sx: ArrayLike, sy: ArrayLike, m_u: float, m_v: float,
                                angle_rad: float) -> np.ndarray:
    """Smith Λ of the anisotropic Beckmann distribution for a direction of slopes ``(x/z, y/z)``.

    By stretch invariance (Heitz 2014, §5.3) Λ is the isotropic one at the projected roughness
    ``m_φ² = cos²φ m_u² + sin²φ m_v²``; from components, ``m_φ² tan²θ = s_u² m_u² + s_v² m_v²``,
    which is the isotropic Λ of ``m = 1`` at that tan².
    """
    su, sv = rotate_slopes(sx, sy, angle_rad)
    return smith_lambda_beckmann(su * su * m_u * m_u + sv * sv * m_v * m_v, 1.0)


# --------------------------------------------------------------------------- Cycles' anisotropy inputs

#: Cycles clamps the Glossy BSDF's Anisotropy to ±0.99 (largest axis ratio (1/0.01)² = 10⁴).
GLOSSY_ANISOTROPY_LIMIT = 0.99
#: The Principled (and Metallic) BSDF's Anisotropic is clamped to [0, 1]: axis ratio at most 1/(1 − 0.9) = 10.
PRINCIPLED_RATIO_LIMIT = 10.0


def glossy_anisotropy(alpha_u: float, alpha_v: float) -> Tuple[float, float]:
    """(Roughness, Anisotropy) of Cycles' Glossy BSDF for α_u ≥ α_v with its tangent along u.

    Cycles (svm_closure.h, Glossy/Anisotropic BSDF; 4.2 and 5.2) sets ``α = Roughness²`` and,
    for Anisotropy A < 0, ``α_x = α/(1 + A)`` along the tangent and ``α_y = α(1 + A)``; so
    ``α = √(α_u α_v)`` and ``A = √(α_v/α_u) − 1`` (in (−1, 0]; ratios above 10⁴ are clamped by Cycles).
    Measured on the flat capture (tests/bpy/test_materials_anisotropic.py).

    Examples
    --------
    >>> r, a = glossy_anisotropy(0.04, 0.01)
    >>> round(r ** 2, 12), round(a, 12)
    (0.02, -0.5)
    """
    if not 0 < alpha_v <= alpha_u:
        raise ValueError(f"need 0 < α_v ≤ α_u, got α_u = {alpha_u}, α_v = {alpha_v}")
    return math.sqrt(math.sqrt(alpha_u * alpha_v)), max(math.sqrt(alpha_v / alpha_u) - 1.0, -GLOSSY_ANISOTROPY_LIMIT)


def principled_anisotropy(alpha_u: float, alpha_v: float) -> Tuple[float, float]:
    """(Roughness, Anisotropic) of Cycles' Principled BSDF for α_u ≥ α_v with its tangent along u.

    Cycles (Principled v2, 4.0+) sets ``α = Roughness²``, ``aspect = √(1 − 0.9 A)``,
    ``α_x = α/aspect`` along the tangent and ``α_y = α·aspect``; so ``α = √(α_u α_v)`` and
    ``A = (1 − α_v/α_u)/0.9``, at most 1 (axis ratio 10, :data:`PRINCIPLED_RATIO_LIMIT`; beyond, A = 1).

    Examples
    --------
    >>> r, a = principled_anisotropy(0.05, 0.005)
    >>> round(r ** 2, 12), round(a, 12)
    (0.015811388301, 1.0)
    """
    if not 0 < alpha_v <= alpha_u:
        raise ValueError(f"need 0 < α_v ≤ α_u, got α_u = {alpha_u}, α_v = {alpha_v}")
    return math.sqrt(math.sqrt(alpha_u * alpha_v)), min((1.0 - alpha_v / alpha_u) / 0.9, 1.0)


def cycles_rotation(angle_deg: float) -> float:
    """Cycles' Rotation input (fraction of a turn about the normal, counter-clockwise seen from it) of u's angle.

    Examples
    --------
    >>> cycles_rotation(-30.0)
    0.9166666666666666
    """
    return (angle_deg / 360.0) % 1.0
