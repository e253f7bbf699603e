"""How far a fit with the light model off overestimates m (the warning of :func:`fit_flat`).

With the light model off, the fit explains the light's blur with the lobe: a Gaussian of
intrinsic σ [px] convolved with the light's uniform disc of radius b [px] (its image in
half-vector space, :meth:`core.fit.model.Capture.light_blur_px`) is fitted by a Gaussian of
width σ_off. That width is *not* √(σ² + b²/4) (the variance sum): the disc flattens the
top, and a least-squares Gaussian over the fitted disc follows the core, so at b ≈ 1.6 σ
the variance sum says +29 % where the fit is +33 % off (tests/core/test_truth_fit.py).
Estimating from the observed half width instead (the old estimate) double-counts the blur
and said +14 %. This module inverts the real relation: it finds the σ whose blurred profile,
fitted by a Gaussian over the same window, has the width the light-off fit found.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize, special

#: Radial samples of the blurred profile and Gauss–Legendre nodes across the disc's radius.
_N_RADIUS, _N_DISC = 400, 48


def _blurred_profile(r: np.ndarray, sigma: float, blur: float) -> np.ndarray:
    """Radial profile of a unit 2-D Gaussian (σ) convolved with a uniform disc (radius ``blur``).

    The azimuthal integral of the Gaussian over a ring of radius ρ is 2π·I₀(rρ/σ²)·e^{…};
    ``i0e`` keeps it finite at large rρ/σ².
    """
    x, w = np.polynomial.legendre.leggauss(_N_DISC)
    rho, w = 0.5 * blur * (x + 1.0), 0.5 * blur * w
    a = r[:, None] * rho[None, :] / sigma ** 2
    ring = rho * np.exp(-(r[:, None] - rho[None, :]) ** 2 / (2.0 * sigma ** 2)) * special.i0e(a)
    return (ring * w).sum(axis=1) / (np.pi * blur ** 2 * sigma ** 2)


def _gaussian_width(r: np.ndarray, y: np.ndarray) -> float:
    """σ of the least-squares A·exp(−r²/2σ²) + C to a radial profile, weighted by ring area."""
    sw = np.sqrt(r)

    def cost(s: float) -> float:
        basis = np.stack([np.exp(-r * r / (2.0 * s * s)), np.ones_like(r)], axis=1) * sw[:, None]
        coef, *_ = np.linalg.lstsq(basis, y * sw, rcond=None)
        return float(np.sum((basis @ coef - y * sw) ** 2))

    return float(optimize.minimize_scalar(cost, bounds=(0.05 * r[-1], r[-1]), method="bounded",
                                          options={"xatol": 1e-6 * r[-1]}).x)


def light_off_bias(sigma_off_px: float, blur_px: float, window_px: float) -> float:
    """Relative bias m_off / m − 1 of a light-off fit whose lobe σ came out as ``sigma_off_px``.

    Parameters
    ----------
    sigma_off_px
        σ of the lobe the light-off fit found [px] (σ = m / √2 in half-vector angle, eq. 10).
    blur_px
        Radius of the light's disc in half-vector space [px].
    window_px
        Radius of the fitted disc [px].

    Returns
    -------
    float
        The bias (0.33 means m is 33 % high). ``inf`` when σ_off is no wider than the
        disc alone would make it (the light explains the whole highlight).

    Examples
    --------
    >>> round(light_off_bias(3.295, 4.0, 21.85), 2)   # m = 0.0015 under a 4 mm LED at 1.16 m
    0.33
    """
    if blur_px <= 0.0:
        return 0.0
    r = np.linspace(0.0, window_px, _N_RADIUS + 1)[1:]

    def excess(sigma: float) -> float:
        return _gaussian_width(r, _blurred_profile(r, sigma, blur_px)) - sigma_off_px

    lo = 0.05 * sigma_off_px  # a 20× bias: past that the disc is the whole highlight
    if excess(lo) >= 0.0:
        return math.inf
    return sigma_off_px / optimize.brentq(excess, lo, sigma_off_px, xtol=1e-6 * sigma_off_px) - 1.0
