"""The interreflection-aware analytic model (issue 21): the analytic model plus a rendered correction.

On a concave object (a cup, a bowl, grooves) light reaches the camera after two or more
glossy reflections; the analytic :class:`~.specular.SpecularModel` is direct light only and
biases m there. The photo is modelled as ``A · (S_direct(m) + Δ) + B · L + C`` with

* ``S_direct`` the analytic model (any m, ~1 ms per evaluation), and
* ``Δ = R(m_r) − S_direct(m_r)``: a Cycles render R of the specular material with the plan's
  bounces at a recent m_r minus the analytic model there, held fixed (:class:`FixedCorrection`).
  Δ is the indirect light *and* whatever the analytic direct model misses (facets far below a
  pixel); at m = m_r the model equals the render. m_r is updated by a secant step on the
  fixed-point map m_r ↦ fitted m (:func:`next_render_m`) until m moves < 0.3 %.

Alternatives tried on the V-grooved plate (0.5 mm pitch, 40² px at 0.12°/px, all-paths photo of
m = 0.02; ``tests/bpy/test_curved_fit.py``): the indirect light alone (Glossy Indirect × Glossy
Color, equal to an all-paths minus a direct-only render to 1e-7) held fixed gave −2.9 %, no
better than direct only (−2.0 %), because the analytic direct part of sub-pixel facets is off by
up to 14 % RMS at s = 4; linear in ln m between renders at two m it gave −4.7 … −11.6 % (the
difference of two 64-spp renders over Δln m = 0.1 amplifies their noise 10×). The correction
gives −0.85 % (render method −0.4 %) with 4 renders.

The caller (``addon.curved``) renders; this module only combines: everything here is numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

#: Render again when the refit moved m by more than this in ln m (0.3 %); at most
#: INDIRECT_ROUNDS all-paths renders.
INDIRECT_RERENDER = 3e-3
INDIRECT_ROUNDS = 3


@dataclass(frozen=True)
class FixedCorrection:
    """A rendered image added to the analytic model, independent of m (``R(m_r) − S_direct(m_r)``)."""

    image: np.ndarray

    def __call__(self, m: float) -> np.ndarray:
        return self.image


@dataclass(frozen=True)
class WithIndirect:
    """``m ↦ S_direct(m) + correction(m)``; restricts like a :class:`~.specular.SpecularModel`."""

    direct: Any                     # SpecularModel (or a restricted one)
    indirect: LinearizedIndirect

    def restrict(self, pixels: np.ndarray) -> "WithIndirect":
        return WithIndirect(self.direct.restrict(pixels), self.indirect)

    def __call__(self, m: float) -> np.ndarray:
        return self.direct(m) + self.indirect(m)


def next_render_m(history: list[tuple[float, float]]) -> float:
    """Where to render next: ``(m rendered, m fitted)`` pairs of the fixed-point map m ↦ fit(m).

    One pair: the fitted m (plain iteration). Two or more: the secant root of fit(m) − m on
    ln m through the last two (the map contracts by about the indirect share, so plain
    iteration crawls; the secant step lands near the fixed point at once).

    Examples
    --------
    >>> round(next_render_m([(0.0196, 0.0192), (0.0192, 0.0194)]), 5)
    0.01933
    """
    (ma, fa), (mb, fb) = history[-2:] if len(history) >= 2 else (history[-1], history[-1])
    if len(history) < 2:
        return fb
    ua, ub = math.log(ma), math.log(mb)
    ha, hb = math.log(fa) - ua, math.log(fb) - ub
    if hb == ha:
        return fb
    return math.exp(ub - hb * (ub - ua) / (hb - ha))


def stderr_with_render_noise(m_stderr: float, rmse: float, render_noise: float) -> float:
    """σ(m) that also counts the Monte-Carlo noise of the rendered correction.

    The correction's pixel noise (standard deviation ``render_noise``, the plan's noise target times
    the peak) enters the model the way photo noise enters the data, but it is one fixed draw for
    every m, so the search cannot average it out: the curvature σ (whose scale is the residual
    ``rmse``) is scaled by ``√(1 + (render_noise/rmse)²)``.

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
