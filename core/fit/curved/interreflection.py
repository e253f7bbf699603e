"""The interreflection-aware analytic model (issue 21): direct light in numpy, the rest from renders.

On a concave object (a cup, a bowl, grooves) light reaches the camera after two or more
glossy reflections; the analytic :class:`~.specular.SpecularModel` is direct light only and
biases m there (+1.9 % on the demo's sake cup, +2.8 … +5.4 % on sub-pixel V-grooves). The
photo is modelled as ``A · (S_direct(m) + S_indirect(m)) + B · L + C`` with

* ``S_direct`` the analytic model (exact, any m, ~1 ms per evaluation), and
* ``S_indirect`` Cycles' Glossy Indirect × Glossy Color passes of the specular material
  rendered with the plan's bounces (equal to an all-paths minus a direct-only render, to
  1e-7 of the peak on the V-grooved plate), at the analytic m and held fixed while the direct
  part is refitted (:class:`FixedIndirect`), re-rendered at the new m while m moves by more than
  :data:`INDIRECT_RERENDER`. The alternative tried first, linear in ln m between renders at
  two m (:class:`LinearizedIndirect`), amplifies the renders' Monte-Carlo noise by 1/Δln m
  (10× at ±10 %) and moved m by −4.7 … −11.6 % on the V-grooved plate; held fixed, the noise
  enters once, and the fixed point of "indirect at m ↔ fit" is the full model's optimum.

The caller (``addon.curved``) renders, this module only combines: everything here is numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from ...util.errors import UrushiInputError

#: Step in ln m between the two renders of :class:`LinearizedIndirect` (the alternative).
INDIRECT_STEP = 0.10
#: Re-render the indirect light when the refit moved m by more than this in ln m (0.3 %);
#: at most INDIRECT_ROUNDS renders of it.
INDIRECT_RERENDER = 3e-3
INDIRECT_ROUNDS = 2


@dataclass(frozen=True)
class FixedIndirect:
    """``S_indirect(m) ≈ I(m_render)``: the rendered indirect image, independent of m."""

    image: np.ndarray

    def __call__(self, m: float) -> np.ndarray:
        return self.image


@dataclass(frozen=True)
class LinearizedIndirect:
    """``S_indirect(m) ≈ I₀ + (ln m − ln m₀) · ∂I/∂ln m`` from renders at two m.

    Examples
    --------
    >>> lin = LinearizedIndirect.from_renders([(0.02, np.ones((2, 2))), (0.022, 3 * np.ones((2, 2)))])
    >>> float(lin(0.021)[0, 0]) > 1.0
    True
    """

    m0: float
    image0: np.ndarray
    slope: np.ndarray

    @classmethod
    def from_renders(cls, renders: list[tuple[float, np.ndarray]], near: Optional[float] = None) -> "LinearizedIndirect":
        """The line through the two renders nearest ``near`` in ln m (the first two without it)."""
        if len(renders) < 2:
            raise UrushiInputError("the indirect term needs renders at two different m")
        pts = sorted(renders, key=lambda r: abs(math.log(r[0] / near))) if near else list(renders)
        (ma, ia), (mb, ib) = pts[:2]
        du = math.log(mb / ma)
        if du == 0.0:
            raise UrushiInputError("the indirect term needs renders at two different m")
        ia, ib = np.asarray(ia, dtype=np.float64), np.asarray(ib, dtype=np.float64)
        return cls(m0=float(ma), image0=ia, slope=(ib - ia) / du)

    def __call__(self, m: float) -> np.ndarray:
        return self.image0 + (math.log(m) - math.log(self.m0)) * self.slope


@dataclass(frozen=True)
class WithIndirect:
    """``m ↦ S_direct(m) + S_indirect(m)``; restricts like a :class:`~.specular.SpecularModel`."""

    direct: Any                     # SpecularModel (or a restricted one)
    indirect: LinearizedIndirect

    def restrict(self, pixels: np.ndarray) -> "WithIndirect":
        return WithIndirect(self.direct.restrict(pixels), self.indirect)

    def __call__(self, m: float) -> np.ndarray:
        return self.direct(m) + self.indirect(m)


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
