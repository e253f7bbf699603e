"""Microfacet distributions, the lobe registry and the Cook–Torrance BRDF (paper §4.1, eq. 8–11 and 14).

The Smith shadowing and Fresnel factors are in :mod:`.smith` and :mod:`.fresnel` (re-exported
here); the anisotropic Beckmann lobe is :mod:`.anisotropic`.

Every function is vectorized over numpy arrays, computes in float64 and works in the log
domain where values span decades, so that it is finite and accurate for roughness
``m`` from 1e-5 to 1 and for angles up to 90°:

* angles enter as ``tan2 = tan²φ`` computed from vector components
  (:func:`tan2_from_components`), never as ``1 − cos²``;
* ``1/cos⁴φ`` is written ``(1 + tan²φ)²`` and combined with the exponential in logs, so
  ``1/m²`` (1e10 at m = 1e-5) never multiplies an underflowed exponential;
* ``tan2 = inf`` (φ = 90°) is a valid input and gives the limit value.

Conventions
-----------
``*_paper`` functions are the paper's formulas verbatim (no 1/π): eq. 10 is
``f = exp(−tan²φ/m²) / (m² cos⁴φ)``. ``*_ndf`` functions are the normalized normal
distribution functions of Cycles and Mitsuba (``∫ D cos θ dω = 1``), which equal the
paper's functions divided by π. Beckmann ``m`` is the RMS slope, which is Cycles' and
Mitsuba's Beckmann α (a Cycles roughness input ``r`` maps to ``α = r²``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Literal, Optional

import numpy as np
from numpy.typing import ArrayLike

# The Smith and Fresnel factors live in their own modules; re-exported here because the lobe
# registry and the full BRDF below use them and callers reach the whole optics API as ``mf.*``.
from .fresnel import f0_from_ior, fresnel_dielectric, fresnel_schlick, ior_from_f0  # noqa: F401
from .smith import (d_smith_lambda_beckmann_dm, d_smith_lambda_ggx_dm, smith_g1_beckmann,  # noqa: F401
                    smith_g1_ggx, smith_g2_height_correlated, smith_lambda_beckmann, smith_lambda_ggx)

_LOG_PI = math.log(math.pi)


def _f64(x: ArrayLike) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)


def tan2_from_components(hx: ArrayLike, hy: ArrayLike, hz: ArrayLike) -> np.ndarray:
    """tan²φ of a vector ``(hx, hy, hz)`` with respect to +Z: ``(hx² + hy²) / hz²``.

    The vector need not be normalized. ``hz = 0`` gives ``inf`` (φ = 90°). Accurate for
    tiny angles, unlike ``(1 − cos²φ) / cos²φ`` which loses all digits below ~1e-8 rad.
    """
    hx, hy, hz = _f64(hx), _f64(hy), _f64(hz)
    with np.errstate(divide="ignore", invalid="ignore"):
        return (hx * hx + hy * hy) / (hz * hz)


def tan2_about(vec: ArrayLike, normal: ArrayLike) -> np.ndarray:
    """tan² of the angle between vectors ``vec`` (..., 3) and ``normal`` (..., 3).

    ``|v × n|² / (v · n)²`` from components; neither vector need be normalized.
    Vectors on the far side of the normal (``v · n < 0``) give their tan² all the same;
    callers that care test the sign of ``v · n``.
    """
    v, n = _f64(vec), _f64(normal)
    cross = np.cross(v, n)
    dot = np.sum(v * n, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.sum(cross * cross, axis=-1) / (dot * dot)


# --------------------------------------------------------------------------- Beckmann

def log_beckmann_paper(tan2: ArrayLike, m: ArrayLike) -> np.ndarray:
    """Natural log of the paper's Beckmann function, eq. 10.

    ``log f = −2 log m + 2 log(1 + tan²φ) − tan²φ / m²`` (``1/cos⁴ = (1 + tan²)²``).

    Parameters
    ----------
    tan2
        tan²φ of the half-vector with respect to the surface normal, ≥ 0 (``inf`` allowed).
    m
        Beckmann roughness (RMS slope), > 0.

    Returns
    -------
    ndarray
        ``log f``; ``-inf`` at φ = 90°.
    """
    t, m = _f64(tan2), _f64(m)
    with np.errstate(invalid="ignore", over="ignore"):
        out = -2.0 * np.log(m) + 2.0 * np.log1p(t) - t / (m * m)
    # inf − inf at tan² = inf: the exponential wins, f → 0.
    return np.where(np.isinf(t), -np.inf, out)


def beckmann_paper(tan2: ArrayLike, m: ArrayLike) -> np.ndarray:
    """The paper's Beckmann function, eq. 10: ``exp(−tan²φ/m²) / (m² cos⁴φ)`` (no 1/π).

    Its peak value is ``1/m²``. See :func:`log_beckmann_paper` for the arguments.
    """
    return np.exp(log_beckmann_paper(tan2, m))


def log_beckmann_ndf(tan2: ArrayLike, m: ArrayLike) -> np.ndarray:
    """Log of the normalized Beckmann NDF ``D = f_eq10 / π`` (Cycles' and Mitsuba's)."""
    return log_beckmann_paper(tan2, m) - _LOG_PI


def beckmann_ndf(tan2: ArrayLike, m: ArrayLike) -> np.ndarray:
    """Normalized Beckmann NDF ``exp(−tan²θ/m²) / (π m² cos⁴θ)``, ``∫ D cos θ dω = 1``."""
    return np.exp(log_beckmann_ndf(tan2, m))


def d_log_beckmann_paper_dm(tan2: ArrayLike, m: ArrayLike) -> np.ndarray:
    """∂/∂m of :func:`log_beckmann_paper`: ``−2/m + 2 tan²φ / m³`` (same for the NDF)."""
    t, m = _f64(tan2), _f64(m)
    return -2.0 / m + 2.0 * t / (m * m * m)


# --------------------------------------------------------------------------- GGX

def log_ggx_paper(tan2: ArrayLike, m: ArrayLike) -> np.ndarray:
    """Log of the paper's GGX function, eq. 11: ``m² / (cos⁴φ (m² + tan²φ)²)``.

    Written ``2 log m + 2 log1p((1 − m²)/(m² + tan²φ))`` because
    ``(1 + tan²)/(m² + tan²) = 1 + (1 − m²)/(m² + tan²)``; finite at tan² = inf (→ 2 log m).
    """
    t, m = _f64(tan2), _f64(m)
    m2 = m * m
    return 2.0 * np.log(m) + 2.0 * np.log1p((1.0 - m2) / (m2 + t))


def ggx_paper(tan2: ArrayLike, m: ArrayLike) -> np.ndarray:
    """The paper's GGX function, eq. 11 (no 1/π); peak value ``1/m²``."""
    return np.exp(log_ggx_paper(tan2, m))


def ggx_ndf(tan2: ArrayLike, alpha: ArrayLike) -> np.ndarray:
    """Normalized GGX (Trowbridge–Reitz) NDF ``α² / (π cos⁴θ (α² + tan²θ)²)``."""
    return np.exp(log_ggx_paper(tan2, alpha) - _LOG_PI)


def d_log_ggx_paper_dm(tan2: ArrayLike, m: ArrayLike) -> np.ndarray:
    """∂/∂m of :func:`log_ggx_paper`: ``2/m − 4m/(m² + tan²φ)``."""
    t, m = _f64(tan2), _f64(m)
    return 2.0 / m - 4.0 * m / (m * m + t)


# --------------------------------------------------------------------------- empirical lobes

def log_cos(theta: ArrayLike) -> np.ndarray:
    """``log cos θ`` accurate for tiny θ: ``log1p(−2 sin²(θ/2))``; ``-inf`` for θ ≥ 90°."""
    th = _f64(theta)
    s = np.sin(0.5 * th)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.log1p(-2.0 * s * s)
    return np.where(np.abs(th) >= 0.5 * math.pi, -np.inf, out)


def phong(theta: ArrayLike, m: ArrayLike) -> np.ndarray:
    """Phong lobe, eq. 8 with β = 1: ``cos^m θ`` (0 beyond 90°).

    θ is the angle between the mirror direction of the light and the view direction, in
    radians; ``m`` is the (dimensionless) Phong exponent, not a Beckmann roughness.
    """
    m = _f64(m)
    with np.errstate(invalid="ignore"):
        out = np.exp(m * log_cos(theta))
    return np.where(np.isnan(out), 0.0, out)


def gaussian_lobe(theta: ArrayLike, m: ArrayLike) -> np.ndarray:
    """Gaussian lobe, eq. 9 with β = 1: ``exp(−m θ²)`` (θ in radians, m in 1/rad²)."""
    th, m = _f64(theta), _f64(m)
    return np.exp(-m * th * th)


# --------------------------------------------------------------------------- the lobe registry

def _theta_mirror(tan2: ArrayLike) -> np.ndarray:
    """θ = 2φ_h: mirror direction vs. view for co-located light and camera (eq. 8–9's angle)."""
    return 2.0 * np.arctan(np.sqrt(_f64(tan2)))


def _beckmann_m_free(tan2: ArrayLike) -> np.ndarray:
    """The m-free part of ``log_beckmann_paper``: ``2 log(1 + tan²)``."""
    return 2.0 * np.log1p(_f64(tan2))


def _beckmann_m_part(tan2: ArrayLike, m: float) -> np.ndarray:
    """The rest, ``−tan²/m² − 2 log m``: one multiply-add per sample for each new m (a new array)."""
    out = _f64(tan2) * (-1.0 / (m * m))
    out -= 2.0 * math.log(m)
    return out


def _no_m_free(tan2: ArrayLike) -> np.ndarray:
    return np.zeros_like(_f64(tan2))


@dataclass(frozen=True)
class Lobe:
    """One specular lobe of the paper (eq. 8–11): everything a fit needs, in one place.

    Attributes
    ----------
    name, parameter_name
        Registry key and the parameter's meaning (for reports).
    log_paper, d_log_paper_dp
        ``log f(tan²φ_h; p)`` of the paper's formula (no 1/π, peak ``1/m²`` for Beckmann
        and GGX) and its ∂/∂p.
    from_width
        The parameter whose lobe matches a Beckmann lobe of RMS slope ``m`` near its peak
        (Beckmann/GGX: m; Phong ``1/(2m²)``; Gaussian ``1/(4m²)``, with θ = 2φ_h).
    smith_lambda, d_smith_lambda_dp
        Smith Λ(tan²θ; p) and ∂Λ/∂p of the microfacet lobes; ``None`` for the empirical ones.
    lambda_negligible
        Below this ``p² tan²θ``, Λ < 1e-18 and G = 1 to double precision (fast paths skip it):
        Beckmann ``Λ ≈ e^(−a²)/(4a³√π)`` with ``a = 1/(p tanθ)`` ≥ 6; GGX ``Λ ≈ p² tan²θ / 4``.
    m_free, m_part
        ``log_paper = m_free(tan²) + m_part(tan², p)``: a fit evaluating many p on fixed
        samples computes ``m_free`` once (Beckmann: all the logs).

    Examples
    --------
    >>> lobe = LOBES["ggx"]
    >>> round(float(lobe.paper(0.0, 0.1)), 9)          # peak 1/m²
    100.0
    >>> round(float(LOBES["phong"].from_width(0.1)), 9)
    50.0
    """

    name: str
    parameter_name: str
    log_paper: Callable[[ArrayLike, float], np.ndarray]
    d_log_paper_dp: Callable[[ArrayLike, float], np.ndarray]
    from_width: Callable[[ArrayLike], np.ndarray]
    smith_lambda: Optional[Callable[[ArrayLike, float], np.ndarray]] = None
    d_smith_lambda_dp: Optional[Callable[[ArrayLike, float], np.ndarray]] = None
    lambda_negligible: float = 0.0
    m_free: Callable[[ArrayLike], np.ndarray] = _no_m_free
    m_part: Optional[Callable[[ArrayLike, float], np.ndarray]] = None

    @property
    def microfacet(self) -> bool:
        """Whether the lobe is a microfacet NDF with a Smith term (Beckmann, GGX)."""
        return self.smith_lambda is not None

    def paper(self, tan2: ArrayLike, p: float) -> np.ndarray:
        """The paper's lobe ``f`` (0 where its log is −inf)."""
        return np.exp(self.log_paper(tan2, p))

    def d_paper_dp(self, tan2: ArrayLike, p: float) -> np.ndarray:
        """∂f/∂p = f · ∂log f/∂p, 0 where f = 0."""
        f = self.paper(tan2, p)
        with np.errstate(invalid="ignore"):
            d = f * self.d_log_paper_dp(tan2, p)
        return np.where(f == 0.0, 0.0, d)

    def log_ndf(self, tan2: ArrayLike, p: float) -> np.ndarray:
        """Log of the normalized NDF (``f/π``, ``∫ D cos θ dω = 1``) of a microfacet lobe."""
        return self.log_paper(tan2, p) - _LOG_PI

    def log_ndf_m_part(self, tan2: ArrayLike, p: float) -> np.ndarray:
        """The part of ``log_ndf = m_free + log_ndf_m_part − log π`` a fit recomputes for each p."""
        return self.m_part(tan2, p) if self.m_part is not None else self.log_paper(tan2, p)

    def paper_prepared(self, tan2: np.ndarray, p: float, m_free: np.ndarray) -> np.ndarray:
        """:meth:`paper` given ``m_free = self.m_free(tan2)`` computed once (in place, one exp)."""
        out = self.log_ndf_m_part(tan2, p)
        out += m_free
        with np.errstate(under="ignore"):
            return np.exp(out, out=out)


def _theta2_mirror(tan2: ArrayLike) -> np.ndarray:
    th = _theta_mirror(tan2)
    return th * th


def _phong_log(tan2: ArrayLike, p: float) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return p * log_cos(_theta_mirror(tan2))


LOBES: dict[str, Lobe] = {
    "beckmann": Lobe("beckmann", "m (eq. 10)", log_beckmann_paper, d_log_beckmann_paper_dm, _f64,
                     smith_lambda_beckmann, d_smith_lambda_beckmann_dm, 1.0 / 36.0, _beckmann_m_free, _beckmann_m_part),
    "ggx": Lobe("ggx", "m (eq. 11)", log_ggx_paper, d_log_ggx_paper_dm, _f64,
                smith_lambda_ggx, d_smith_lambda_ggx_dm, 4e-18),
    "phong": Lobe("phong", "exponent m (eq. 8)", _phong_log, lambda t, p: log_cos(_theta_mirror(t)),
                  lambda m: 0.5 / (_f64(m) * _f64(m))),
    "gaussian": Lobe("gaussian", "m (eq. 9), 1/rad²", lambda t, p: -p * _theta_mirror(t) * _theta_mirror(t),
                     lambda t, p: -_theta2_mirror(t), lambda m: 0.25 / (_f64(m) * _f64(m))),
}


def get_lobe(name: str, microfacet: bool = False) -> Lobe:
    """The registered lobe ``name``; ``microfacet=True`` refuses the empirical ones (ValueError)."""
    lobe = LOBES.get(name)
    if lobe is None:
        raise ValueError(f"model {name!r}: use one of {', '.join(LOBES)}")
    if microfacet and not lobe.microfacet:
        raise ValueError(f"{name!r} is not a microfacet distribution: use beckmann or ggx")
    return lobe


# --------------------------------------------------------------------------- full BRDF

def cook_torrance_specular(n: ArrayLike, l: ArrayLike, v: ArrayLike, m: ArrayLike, ior: ArrayLike,
                           distribution: Literal["beckmann", "ggx"] = "beckmann") -> np.ndarray:
    """Specular factor of eq. 14 as a BRDF: ``F · D · G / (4 (n·l)(n·v))`` in 1/sr.

    Parameters
    ----------
    n, l, v
        Unit normal, direction to the light and direction to the viewer, arrays (..., 3)
        (broadcast against each other).
    m
        Roughness: Beckmann m (RMS slope) or GGX α.
    ior
        Relative index of refraction for the exact dielectric Fresnel ``F(l·h)``.
    distribution
        A microfacet lobe of :data:`LOBES` (``"beckmann"`` or ``"ggx"``). ``D`` is the
        *normalized* NDF (with 1/π), ``G`` the height-correlated Smith term of the same lobe.

    Returns
    -------
    ndarray
        The BRDF (shape of the broadcast inputs without the last axis); 0 where the light
        or the viewer is below the surface.

    Notes
    -----
    The paper writes the term ``c F0 f G / ((n·v)(n·l))`` with ``f`` of eq. 10 (no 1/π)
    and an unspecified constant ``c``. The microfacet derivation fixes it: ``D = f/π`` and
    the factor 4 is the Jacobian of the reflection about the half-vector, so ``c = 1/(4π)``
    with ``F0`` replaced by the angle-dependent ``F(l·h)``.
    """
    n, l, v = _f64(n), _f64(l), _f64(v)
    h = l + v
    h_len = np.sqrt(np.sum(h * h, axis=-1, keepdims=True))
    with np.errstate(divide="ignore", invalid="ignore"):
        h_unit = h / h_len
    nl = np.sum(n * l, axis=-1)
    nv = np.sum(n * v, axis=-1)
    lh = np.sum(l * h_unit, axis=-1)
    t_h, t_l, t_v = tan2_about(h, n), tan2_about(l, n), tan2_about(v, n)
    lobe = get_lobe(distribution, microfacet=True)
    d = np.exp(lobe.log_ndf(t_h, m))
    g = smith_g2_height_correlated(lobe.smith_lambda(t_l, m), lobe.smith_lambda(t_v, m))
    f = fresnel_dielectric(lh, ior)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = f * d * g / (4.0 * nl * nv)
    return np.where((nl > 0.0) & (nv > 0.0) & np.isfinite(out), out, 0.0)
