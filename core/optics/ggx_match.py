"""GGX roughness that best imitates a Beckmann lobe (for Principled BSDF, which has no Beckmann).

There is no exact equivalence: GGX slopes have infinite variance, so its lobe has a
narrower core and far heavier tails than Beckmann's. We write α_GGX = k·m and choose k by
a *criterion* over the part of the lobe a photograph of the highlight sees, the 1-D
profile through the peak for 0 ≤ tan θ_h ≤ :data:`WINDOW`·m (Beckmann falls to e⁻⁹ ≈ 1e-4
of its peak there), sampled uniformly in tan θ_h:

``"peak-normalised"`` (default, "shape")
    least squares between the two lobes each divided by its own peak value: the GGX
    highlight has the same *shape* as the Beckmann one. k ≈ 1.20, residual ≈ 3.9 % of the
    peak (RMS). The GGX peak is then 1/k² ≈ 0.69 of the Beckmann peak, because both
    distributions are normalised and GGX spends energy in its tails.
``"free-amplitude"``
    least squares with the best scale factor: k ≈ 1.16, residual ≈ 4.1 %.
``"absolute"``
    least squares between the normalised NDFs themselves (matches radiance, not shape):
    k ≈ 0.96, residual ≈ 8.6 % of the peak.
``"fwhm"``
    equal full width at half maximum (small-angle limit): k = √(ln 2 / (√2 − 1)) ≈ 1.294,
    residual ≈ 4.8 %.
``"curvature"``
    equal second derivative of the log at the peak: k = √2, residual ≈ 7.3 %.

The residual reported for every criterion is the same measure, the RMS difference of the
peak-normalised profiles in units of the peak, so criteria can be compared. For m ≪ 1 the
result does not depend on m (k = 1.2009 from m = 1e-5 to 1e-3; both lobes are functions of tan θ_h/m times a common
1/cos⁴ θ_h); it drifts for m ≳ 0.1 (1.195 at 0.1, 1.058 at 0.5), so it is computed per m. Numbers above are for
m = 0.01 (``tests/core/test_ggx_match.py``).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy.optimize import minimize_scalar

from .microfacet import beckmann_ndf, ggx_ndf

#: Half-width of the matching window in units of m (tan θ_h from 0 to WINDOW·m).
WINDOW = 3.0
#: Samples of the matching window.
N_SAMPLES = 601

CRITERIA = ("peak-normalised", "free-amplitude", "absolute", "fwhm", "curvature")

_ANALYTIC_K = {"fwhm": math.sqrt(math.log(2.0) / (math.sqrt(2.0) - 1.0)), "curvature": math.sqrt(2.0)}


def _window_tan2(m: float) -> np.ndarray:
    t = np.linspace(0.0, WINDOW * m, N_SAMPLES)
    return t * t


def _shape_residual(alpha: float, m: float) -> float:
    """RMS difference of the peak-normalised profiles (units of the peak)."""
    t2 = _window_tan2(m)
    b = beckmann_ndf(t2, m)
    g = ggx_ndf(t2, alpha)
    return float(np.sqrt(np.mean((g / g[0] - b / b[0]) ** 2)))


def _objective(criterion: str, m: float):
    t2 = _window_tan2(m)
    b = beckmann_ndf(t2, m)

    def cost(k: float) -> float:
        g = ggx_ndf(t2, k * m)
        if criterion == "peak-normalised":
            diff = g / g[0] - b / b[0]
        elif criterion == "free-amplitude":
            diff = (float(g @ b) / float(g @ g)) * g - b
        else:  # absolute
            diff = g - b
        return float(np.mean(diff * diff))

    return cost


@functools.lru_cache(maxsize=256)
def ggx_k(m: float = 0.01, criterion: str = "peak-normalised") -> float:
    """The factor k in α_GGX = k·m for Beckmann roughness ``m`` (see the module docstring)."""
    if criterion not in CRITERIA:
        raise ValueError(f"criterion {criterion!r}: use one of {', '.join(CRITERIA)}")
    if not (m > 0.0 and math.isfinite(m)):
        raise ValueError(f"m = {m}: Beckmann roughness must be positive")
    if criterion in _ANALYTIC_K:
        return _ANALYTIC_K[criterion]
    result = minimize_scalar(_objective(criterion, float(m)), bounds=(0.5, 2.0), method="bounded",
                             options={"xatol": 1e-9})
    return float(result.x)


def ggx_alpha_for_beckmann(m: float, criterion: str = "peak-normalised") -> tuple[float, float]:
    """GGX α that imitates a Beckmann lobe of roughness ``m``, and how well.

    Parameters
    ----------
    m
        Beckmann roughness (RMS slope, the paper's m, eq. 10).
    criterion
        One of :data:`CRITERIA` (module docstring).

    Returns
    -------
    (alpha, residual)
        α_GGX = k·m (Principled BSDF's Roughness is √α), and the RMS difference of the
        peak-normalised profiles over 0 ≤ tan θ_h ≤ 3m, in units of the peak.
    """
    alpha = ggx_k(float(m), criterion) * float(m)
    return alpha, _shape_residual(alpha, float(m))
