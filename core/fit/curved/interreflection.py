"""The interreflection-aware analytic model (issue 21): the analytic model plus a rendered correction.

On a concave object (a cup, a bowl, grooves) light reaches the camera after two or more
glossy reflections; the analytic :class:`~.specular.SpecularModel` is direct light only and
biases m there. The photo is modelled as ``A · (S_direct(m) + Δ(m)) + B · L + C`` with

* ``S_direct`` the analytic model (any m, ~1 ms per evaluation), from *one* 4 × 4-sample
  geometry render: no re-render at the supersampling a narrow highlight would ask for, because
* ``Δ(m_r) = R(m_r) − S_direct(m_r)``, a Cycles render R of the specular material with the
  plan's bounces at m_r minus the analytic model there, holds the indirect light *and*
  whatever the coarse analytic direct model misses (facets below a pixel, the quadrature).
  At every rendered m_r the model equals the render, so the fit's fixed point is the render
  method's answer whatever the analytic part's error.
* Between renders Δ is linear in ln m (:class:`Correction`); one render: Δ held fixed.
  Renders share Cycles' seed, so the noise of two renders at nearby m is largely common and
  the slope is not the difference of two independent noises.

The loop (``addon.curved._interreflection``): render at the analytic m₀, refit with Δ fixed
(m₁), render at m₁, refit with Δ linear through both (m₂), render at m₂ only while m moved by
more than max(0.3 %, σ(m)). 1 geometry + ≤ 3 all-paths renders.

Alternatives measured on the V-grooved plate (0.5 mm pitch, 40² px at 0.12°/px, all-paths photo
of m = 0.02; ``tests/bpy/test_curved_fit.py``; docs/capture.md has the table):

* the indirect light alone (Glossy Indirect × Glossy Color) added to an s = 24 analytic model:
  −2.9 %, no better than direct only (−2.0 %): the analytic direct part of sub-pixel facets is
  off by up to 14 % RMS;
* the render itself linear in ln m (no analytic part): −4.7 … −11.6 %;
* Δ held fixed with a secant update of m_r on an s = 24 model: −0.85 % in 4 renders, but the
  s = 24 geometry render was 3.7 s of the 5.6 s (the all-paths renders 0.2 s each);
* Δ held fixed on the s = 4 model: stops at −2 % after 3 renders (the map m_r ↦ fit contracts
  by only ~0.5 there).

The caller (``addon.curved``) renders; this module only combines: everything here is numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

#: Render again while the refit moved m by more than this in ln m (0.3 %) and more than σ(m);
#: at most INDIRECT_ROUNDS all-paths renders.
INDIRECT_RERENDER = 3e-3
INDIRECT_ROUNDS = 3
#: The correction's RMS noise may be this many times the plan's per-pixel target. Measured on the
#: V-grooves (40², 1024-spp all-paths photo, docs/capture.md): 13 spp (the plan's) −8.8 %, 32 spp
#: −0.27 %, 64 −0.36 %, 128 +0.18 %, 576 (factor 1) −0.06 %; factor 4 asks 36 spp there (−1.28 %
#: ± 0.95 %), factor 2 144 spp (+0.13 % ± 0.47 %).
CORRECTION_RMS_FACTOR = 2.0
#: Two renders closer than this in ln m give no slope (their noise would dominate it): Δ is the last one.
MIN_SLOPE_SPAN = 5e-3


@dataclass(frozen=True)
class Correction:
    """``Δ(m)``: rendered corrections ``R(m_r) − S_direct(m_r)``, linear in ln m through the last two.

    ``points`` holds (m_r, image, noise) triples in render order, noise being the render's
    per-pixel Monte-Carlo standard deviation (same units as the image); one triple is a constant.

    Examples
    --------
    >>> c = Correction(((0.01, np.array([1.0]), 0.1), (0.02, np.array([3.0]), 0.1)))
    >>> round(float(c(0.01 * 2 ** 0.5)[0]), 9), round(c.weights(0.04)[1], 6), round(c.noise(0.04), 4)
    (2.0, 2.0, 0.2236)
    """

    points: tuple[tuple[float, np.ndarray, float], ...]

    def weights(self, m: float) -> tuple[float, float]:
        """(w_a, w_b): Δ(m) = w_a Δ(m_a) + w_b Δ(m_b) for the last two points (w_a = 0 for one point,
        or two closer than MIN_SLOPE_SPAN)."""
        if len(self.points) < 2 or abs(math.log(self.points[-1][0] / self.points[-2][0])) < MIN_SLOPE_SPAN:
            return 0.0, 1.0
        ma, mb = self.points[-2][0], self.points[-1][0]
        t = math.log(m / ma) / math.log(mb / ma)
        return 1.0 - t, t

    def noise(self, m: float) -> float:
        """Per-pixel noise of Δ(m): √((w_a σ_a)² + (w_b σ_b)²) (renders taken as independent, the worst
        case: a shared seed makes their noise partly common)."""
        wa, wb = self.weights(m)
        sa = self.points[-2][2] if len(self.points) > 1 else 0.0
        return math.hypot(wa * sa, wb * self.points[-1][2])

    def __call__(self, m: float) -> np.ndarray:
        wa, wb = self.weights(m)
        return self.points[-1][1] if wa == 0.0 else wa * self.points[-2][1] + wb * self.points[-1][1]


@dataclass(frozen=True)
class WithIndirect:
    """``m ↦ S_direct(m) + correction(m)``; restricts like a :class:`~.specular.SpecularModel`."""

    direct: Any                     # SpecularModel (or a restricted one)
    indirect: Correction

    def restrict(self, pixels: np.ndarray) -> "WithIndirect":
        return WithIndirect(self.direct.restrict(pixels), self.indirect)

    def __call__(self, m: float) -> np.ndarray:
        return self.direct(m) + self.indirect(m)


def converged(m_fit: float, m_stderr: float, rendered: list[float]) -> bool:
    """The refit moved less than max(INDIRECT_RERENDER, σ(m)/m) in ln m from the nearest render."""
    move = min(abs(math.log(m_fit / m)) for m in rendered)
    return move <= max(INDIRECT_RERENDER, m_stderr / m_fit if math.isfinite(m_stderr) else 0.0)


def correction_samples(sample_variance: np.ndarray, peak: float, noise_target: float, plan_samples: int) -> int:
    """Samples of the all-paths renders: the plan's, or more where the scatter of one sample
    (:meth:`~.specular.SpecularModel.sample_variance`, which sees texture below a pixel) needs them
    for an RMS noise of CORRECTION_RMS_FACTOR × the plan's target over the region,
    ``⌈mean σ₁² / (k τ peak)²⌉`` (at most 4096). The RMS, not the worst pixel (the plan's rule): a
    pixel holding one bright facet among dark ones scatters by several times its mean, and the
    fit weighs every pixel.

    Examples
    --------
    >>> correction_samples(np.array([0.0, 0.32]), 1.0, 0.01, 35)
    400
    """
    mean = float(np.mean(sample_variance)) if np.size(sample_variance) else 0.0
    need = math.ceil(mean / (CORRECTION_RMS_FACTOR * noise_target * peak) ** 2) if peak > 0 else 0
    return int(min(max(plan_samples, need), 4096))


def render_noise(sample_variance: np.ndarray, samples: int) -> float:
    """RMS over the region of a render's per-pixel Monte-Carlo noise (image units): √(mean σ₁² / spp),
    σ₁² the scatter of one sample (:meth:`~.specular.SpecularModel.sample_variance`). RMS, not the
    worst pixel's: σ(m) weighs every fitted pixel."""
    return float(np.sqrt(np.mean(sample_variance) / max(int(samples), 1)))


def stderr_with_render_noise(m_stderr: float, rmse: float, render_noise: float) -> float:
    """σ(m) that also counts the Monte-Carlo noise of the rendered correction.

    The correction's pixel noise (RMS standard deviation ``render_noise`` in photo units,
    :func:`render_noise` × the amplitude) enters the model the way photo noise enters the data,
    but it is one fixed draw for every m, so the search cannot average it out: the curvature σ
    (whose scale is the residual ``rmse``) is scaled by ``√(1 + (render_noise/rmse)²)``.

    Examples
    --------
    >>> round(stderr_with_render_noise(1e-4, 0.01, 0.01), 8)
    0.00014142
    """
    if not rmse > 0:
        return m_stderr
    return float(m_stderr * math.sqrt(1.0 + (render_noise / rmse) ** 2))


def indirect_share(indirect: np.ndarray, direct: np.ndarray, mask: Optional[np.ndarray] = None) -> float:
    """Share of the model's light in the fitted region that arrived after more than one reflection."""
    ind, dirc = np.asarray(indirect, dtype=np.float64), np.asarray(direct, dtype=np.float64)
    sel = np.ones(ind.shape, bool) if mask is None else np.asarray(mask, bool)
    total = float(np.sum(ind[sel]) + np.sum(dirc[sel]))
    return float(np.sum(ind[sel]) / total) if total > 0 else 0.0


def choose_method(method: str, glossy_bounces: int, bounce_reason: str) -> tuple[str, str]:
    """``auto`` → ``interreflection`` when the plan found glossy interreflection, else ``analytic``;
    an explicit method stays. Returns (method, why)."""
    if method != "auto":
        return method, f"--method {method} given"
    if glossy_bounces > 0:
        return "interreflection", f"auto: {bounce_reason}"
    return "analytic", f"auto: {bounce_reason}"
