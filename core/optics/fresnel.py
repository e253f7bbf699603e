"""Fresnel reflectance of a dielectric coating (paper eq. 14's F and F0).

Vectorized, float64.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def _f64(x: ArrayLike) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)


def fresnel_dielectric(cos_i: ArrayLike, eta: ArrayLike) -> np.ndarray:
    """Exact unpolarized Fresnel reflectance of a dielectric interface.

    Parameters
    ----------
    cos_i
        Cosine of the angle of incidence (its absolute value is used).
    eta
        Relative index ``n_t / n_i`` (e.g. 1.5 for air → lacquer).

    Returns
    -------
    ndarray
        ``F = ½ (g−c)²/(g+c)² · (1 + ((c(g+c) − 1)/(c(g−c) + 1))²)`` with
        ``g² = η² − 1 + c²`` (Walter et al. 2007); 1 under total internal reflection.
    """
    c = np.abs(_f64(cos_i))
    eta = _f64(eta)
    g2 = eta * eta - 1.0 + c * c
    g = np.sqrt(np.maximum(g2, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (g - c) / (g + c)
        b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0)
        f = 0.5 * a * a * (1.0 + b * b)
    return np.where(g2 <= 0.0, 1.0, f)


def fresnel_schlick(cos_i: ArrayLike, f0: ArrayLike) -> np.ndarray:
    """Schlick's approximation ``F0 + (1 − F0)(1 − cos θ)⁵``."""
    c = np.abs(_f64(cos_i))
    f0 = _f64(f0)
    return f0 + (1.0 - f0) * (1.0 - c) ** 5


def f0_from_ior(n: ArrayLike) -> np.ndarray:
    """Reflectance at normal incidence ``((n − 1)/(n + 1))²`` (n relative to air)."""
    n = _f64(n)
    return ((n - 1.0) / (n + 1.0)) ** 2


def ior_from_f0(f0: ArrayLike) -> np.ndarray:
    """Inverse of :func:`f0_from_ior` for n > 1: ``(1 + √F0) / (1 − √F0)``."""
    s = np.sqrt(_f64(f0))
    return (1.0 + s) / (1.0 - s)
