"""Per-photosite radiance estimators for a bracket, accumulated one frame at a time.

Model (research note hdr.md §5): the black-subtracted signal of frame i is
``y_i = L·H_i + n_i`` with ``Var(y_i) = α·L·H_i + σ_r²`` (α: DN per electron, σ_r: read noise, DN),
``H_i = t_i · (ISO_i/ISO_ref) · (N_ref/N_i)²`` the relative exposure. Every estimator is a weighted
mean of ``x_i = y_i/H_i`` over the frames where the photosite is below its clip point:

- ``"sum"``: ``L = Σ y_i / Σ H_i`` (weights w_i = H_i). Unbiased; for shot-noise-limited data it
  is the maximum-likelihood estimate (Hanji et al. 2020). The default.
- ``"debevec"``: Debevec & Malik's hat ``w = min(z, 1 − z)`` of the normalised value
  ``z = y/clip``, zero below ``z = 0.01`` (as colour-hdri); a photosite with no weight anywhere
  (dark in every frame) falls back to Σy/ΣH.
- ``"inverse-variance"``: ``w_i = H_i² / (α·L̂·H_i + σ_r²)`` with L̂ the Σy/ΣH estimate of the
  *shorter* frames only, so weights do not depend on the frame they weight (no bias); the
  first frame below clip uses its own value, which only sets its weight relative to later ones.

The variance of a weighted mean is ``Σ w_i² Var(x_i) / (Σ w_i)²`` =
``(α·L·S1 + σ_r²·S2) / (Σ w_i)²`` with ``S1 = Σ w_i²/H_i`` and ``S2 = Σ w_i²/H_i²``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

ESTIMATORS: tuple[str, ...] = ("sum", "debevec", "inverse-variance")
DEBEVEC_LOW = 0.01


@dataclass(frozen=True)
class NoiseModel:
    """``Var(y) = dn_per_electron · E[y] + read_noise_dn²`` in DN² (``source``: given/estimated)."""

    dn_per_electron: float
    read_noise_dn: float
    source: str


@dataclass
class Accumulator:
    """Running sums over frames for one estimator; arrays have the planes' shape (4, h, w).

    ``sum_y``/``sum_h``/``count`` are kept for every estimator: they give the valid mask and the
    pooled Σy/ΣH that the inverse-variance weights need.
    """

    estimator: str
    shape: tuple[int, ...]
    sum_y: np.ndarray = field(init=False)
    sum_h: np.ndarray = field(init=False)
    count: np.ndarray = field(init=False)
    num: np.ndarray | None = field(init=False, default=None)
    den: np.ndarray | None = field(init=False, default=None)
    s1: np.ndarray | None = field(init=False, default=None)
    s2: np.ndarray | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        if self.estimator not in ESTIMATORS:
            from ..util.errors import UrushiInputError

            raise UrushiInputError(f"estimator {self.estimator!r}; choose one of {', '.join(ESTIMATORS)}")
        self.sum_y = np.zeros(self.shape)
        self.sum_h = np.zeros(self.shape)
        self.count = np.zeros(self.shape, dtype=np.uint8)
        if self.estimator != "sum":
            self.num, self.den = np.zeros(self.shape), np.zeros(self.shape)
            self.s1, self.s2 = np.zeros(self.shape, np.float32), np.zeros(self.shape, np.float32)

    def add(self, y: np.ndarray, clip: np.ndarray, exposure: float, noise: NoiseModel | None) -> np.ndarray:
        """Add one frame: ``y`` (4, h, w) DN above black, ``clip`` (4,) DN; returns the unsaturated mask."""
        unsat = y < clip[:, None, None].astype(y.dtype)
        if self.estimator == "inverse-variance":
            alpha, sigma2 = (noise.dn_per_electron, noise.read_noise_dn ** 2) if noise else (1.0, 0.0)
            pooled = np.divide(self.sum_y, self.sum_h, out=np.maximum(y / exposure, 0.0), where=self.count > 0)
            weight = exposure ** 2 / (alpha * np.maximum(pooled, 0.0) * exposure + sigma2 + 1e-12)
        elif self.estimator == "debevec":
            z = y / clip[:, None, None]
            weight = np.where(z >= DEBEVEC_LOW, np.minimum(z, 1.0 - z), 0.0)
        np.add(self.sum_y, y, out=self.sum_y, where=unsat)
        np.add(self.sum_h, exposure, out=self.sum_h, where=unsat)
        np.add(self.count, 1, out=self.count, where=unsat, casting="unsafe")
        if self.estimator != "sum":
            np.add(self.num, weight * (y / exposure), out=self.num, where=unsat)
            np.add(self.den, weight, out=self.den, where=unsat)
            w2 = weight * weight / exposure
            np.add(self.s1, w2, out=self.s1, where=unsat, casting="unsafe")
            np.add(self.s2, w2 / exposure, out=self.s2, where=unsat, casting="unsafe")
        return unsat

    def result(self, noise: NoiseModel | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Radiance (DN per unit exposure), valid mask and variance (NaN without a noise model).

        Photosites never below their clip point get radiance 0 here; the caller puts the lower bound.
        """
        valid = self.count > 0
        sums = (self.sum_y, self.sum_h, self.sum_h, self.count)
        radiance, variance = self._mean_and_variance(*sums, valid, noise)
        if self.estimator != "sum":
            weighted = valid & (self.den > 0)
            r, v = self._mean_and_variance(self.num, self.den, self.s1, self.s2, weighted, noise)
            radiance, variance = np.where(weighted, r, radiance), np.where(weighted, v, variance)
        return radiance, valid, variance

    def _mean_and_variance(self, num, den, s1, s2, where, noise):
        radiance = np.divide(num, den, out=np.zeros(self.shape), where=where)
        variance = np.full(self.shape, np.nan)
        if noise is not None:
            np.divide(noise.dn_per_electron * np.maximum(radiance, 0.0) * s1 + noise.read_noise_dn ** 2 * s2,
                      den * den, out=variance, where=where)
        return radiance, variance
