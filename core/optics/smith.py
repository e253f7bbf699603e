"""Smith masking–shadowing of the microfacet lobes (paper eq. 14's G; Walter et al. 2007, Heitz 2014).

Vectorized, float64; angles enter as ``tan²θ`` from components (see
:func:`urushi.core.optics.microfacet.tan2_from_components`). ``tan2 = inf`` (θ = 90°) is valid.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy import special

_SQRT_PI = math.sqrt(math.pi)


def _f64(x: ArrayLike) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)


def smith_lambda_beckmann(tan2_theta: ArrayLike, m: ArrayLike) -> np.ndarray:
    """Exact Smith Λ for the Beckmann distribution (Walter et al. 2007, Heitz 2014).

    ``Λ = (erf(a) − 1)/2 + exp(−a²)/(2a√π)`` with ``a = 1/(m tanθ)``, evaluated as
    ``exp(−a²) (1/(2a√π) − erfcx(a)/2)`` to avoid cancelling two tiny numbers.
    0 at normal incidence, ``inf`` at 90°. (Cycles uses a rational approximation of this.)
    """
    t, m = _f64(tan2_theta), _f64(m)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        a = 1.0 / (m * np.sqrt(t))
        lam = np.exp(-a * a) * (0.5 / (a * _SQRT_PI) - 0.5 * special.erfcx(a))
    lam = np.where(np.isinf(a), 0.0, lam)
    lam = np.where(a == 0.0, np.inf, lam)
    return np.maximum(lam, 0.0)


def d_smith_lambda_beckmann_dm(tan2_theta: ArrayLike, m: ArrayLike) -> np.ndarray:
    """∂Λ/∂m for Beckmann: ``exp(−a²) / (2 a √π m)`` with ``a = 1/(m tanθ)``."""
    t, m = _f64(tan2_theta), _f64(m)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        a = 1.0 / (m * np.sqrt(t))
        d = np.exp(-a * a) / (2.0 * a * _SQRT_PI * m)
    d = np.where(np.isinf(a), 0.0, d)
    return np.where(a == 0.0, np.inf, d)


def smith_g1_beckmann(tan2_theta: ArrayLike, m: ArrayLike) -> np.ndarray:
    """Smith masking ``G1 = 1 / (1 + Λ)`` for Beckmann."""
    return 1.0 / (1.0 + smith_lambda_beckmann(tan2_theta, m))


def smith_lambda_ggx(tan2_theta: ArrayLike, alpha: ArrayLike) -> np.ndarray:
    """Exact Smith Λ for GGX: ``(√(1 + α² tan²θ) − 1)/2``, written without cancellation."""
    t, a = _f64(tan2_theta), _f64(alpha)
    x = a * a * t
    with np.errstate(invalid="ignore"):
        lam = x / (2.0 * (np.sqrt(1.0 + x) + 1.0))
    return np.where(np.isinf(x), np.inf, lam)


def d_smith_lambda_ggx_dm(tan2_theta: ArrayLike, alpha: ArrayLike) -> np.ndarray:
    """∂Λ/∂α for GGX: ``α tan²θ / (2 √(1 + α² tan²θ))``."""
    t, a = _f64(tan2_theta), _f64(alpha)
    x = a * a * t
    with np.errstate(invalid="ignore"):
        d = a * t / (2.0 * np.sqrt(1.0 + x))
    # tan² = inf: d → √t/2 → inf.
    return np.where(np.isinf(t), np.inf, d)


def smith_g1_ggx(tan2_theta: ArrayLike, alpha: ArrayLike) -> np.ndarray:
    """Smith masking ``G1 = 1 / (1 + Λ)`` for GGX."""
    return 1.0 / (1.0 + smith_lambda_ggx(tan2_theta, alpha))


def smith_g2_height_correlated(lambda_i: ArrayLike, lambda_o: ArrayLike) -> np.ndarray:
    """Height-correlated masking–shadowing ``G2 = 1 / (1 + Λ(ωi) + Λ(ωo))`` (Heitz 2014)."""
    return 1.0 / (1.0 + _f64(lambda_i) + _f64(lambda_o))
