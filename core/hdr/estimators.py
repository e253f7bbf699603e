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
#: Frames one merge can take: one bit each in a photosite's mask (``Accumulator.used``).
MAX_FRAMES = 64


@dataclass(frozen=True)
class NoiseModel:
    """``Var(y) = dn_per_electron · E[y] + read_noise_dn²`` in DN² (``source``: given/estimated)."""

    dn_per_electron: float
    read_noise_dn: float
    source: str


def frame_bits(frames: int) -> type:
    """The unsigned dtype of a mask with one bit per frame (at most :data:`MAX_FRAMES`)."""
    for dtype in (np.uint8, np.uint16, np.uint32, np.uint64):
        if frames <= 8 * np.dtype(dtype).itemsize:
            return dtype
    from ..util.errors import UrushiInputError

    raise UrushiInputError(f"{frames} frames in one bracket; at most {MAX_FRAMES} can be merged (every frame "
                           f"is one bit of a photosite's mask): leave out frames between the others")


@dataclass
class Accumulator:
    """Running sums over frames for one estimator, in a frame's site layout (``readers.RawFrame``).

    Frames are added chunk by chunk (a slice of the first axis), so that the whole work of a frame
    is done while its chunk is in the cache. Kept for every estimator: ``sum_y`` (float32: the sum
    of integer DN values stays exact below 2^24, i.e. for any 64 frames of 16-bit data) and
    ``used``, one bit per frame where the photosite was below its clip point. ``Σ H`` and the
    frame count of a photosite are looked up from ``used`` one byte at a time (tables of 256 sums in
    frame order), which replaces a float64 ``Σ H`` and a count per photosite (13 B) by 1 B up to 8
    frames. The weighted estimators add ``num``/``den`` (float64) and ``s1``/``s2`` (float32).
    """

    estimator: str
    shape: tuple[int, ...]
    frames: int
    #: Relative exposure H of each frame, appended as it becomes known (the measured ratios give a
    #: frame's H only after its pass); a frame's H is needed by the weights and the final sums.
    exposures: list[float] = field(default_factory=list)
    sum_y: np.ndarray = field(init=False)
    used: np.ndarray = field(init=False)
    num: np.ndarray | None = field(init=False, default=None)
    den: np.ndarray | None = field(init=False, default=None)
    s1: np.ndarray | None = field(init=False, default=None)
    s2: np.ndarray | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        if self.estimator not in ESTIMATORS:
            from ..util.errors import UrushiInputError

            raise UrushiInputError(f"estimator {self.estimator!r}; choose one of {', '.join(ESTIMATORS)}")
        self.sum_y = np.zeros(self.shape, np.float32)
        self.used = np.zeros(self.shape, frame_bits(self.frames))
        if self.estimator != "sum":
            self.num, self.den = np.zeros(self.shape), np.zeros(self.shape)
            self.s1, self.s2 = np.zeros(self.shape, np.float32), np.zeros(self.shape, np.float32)
        self._tables: tuple[tuple[float, ...], list[tuple[np.ndarray, np.ndarray]]] = ((), [])

    def _lookup(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per byte of ``used``: Σ H over the frames of its set bits (added in frame order), and their count."""
        if self._tables[0] != tuple(self.exposures):
            tables = []
            for first in range(0, self.frames, 8):
                h, n = np.zeros(256), np.zeros(256)
                for bit, exposure in enumerate(self.exposures[first:first + 8]):
                    has = (np.arange(256) >> bit) & 1 == 1
                    h[has] += exposure
                    n[has] += 1
                tables.append((h, n))
            self._tables = (tuple(self.exposures), tables)
        return self._tables[1]

    def sums(self, rows: slice) -> tuple[np.ndarray, np.ndarray]:
        """``Σ H`` (float64) and the number of frames used, per photosite of the chunk ``rows``."""
        used = self.used[rows]
        tables = self._lookup()
        if len(tables) == 1:
            return tables[0][0][used], tables[0][1][used]
        sum_h, count = np.zeros(used.shape), np.zeros(used.shape)
        for byte, (h, n) in enumerate(tables):
            index = (used >> np.array(8 * byte, used.dtype)) & np.array(255, used.dtype)
            sum_h += h[index]
            count += n[index]
        return sum_h, count

    def add(self, rows: slice, y: np.ndarray, unsat: np.ndarray, frame: int, clip: np.ndarray,
            noise: NoiseModel | None) -> None:
        """Add frame number ``frame`` on the chunk ``rows``: ``y`` DN above black (float32), ``unsat``
        where it is below ``clip`` (per site, broadcastable), with the noise model for the weights.
        The weighted estimators need the frame's H (``exposures[frame]``) now, ``"sum"`` only at the end."""
        if self.estimator != "sum":
            exposure = self.exposures[frame]
        if self.estimator == "inverse-variance":
            alpha, sigma2 = (noise.dn_per_electron, noise.read_noise_dn ** 2) if noise else (1.0, 0.0)
            sum_h, _ = self.sums(rows)
            pooled = np.divide(self.sum_y[rows], sum_h, out=np.maximum(y / exposure, 0.0), where=sum_h > 0)
            weight = exposure ** 2 / (alpha * np.maximum(pooled, 0.0) * exposure + sigma2 + 1e-12)
        elif self.estimator == "debevec":
            z = y / clip
            weight = np.where(z >= DEBEVEC_LOW, np.minimum(z, 1.0 - z), 0.0)
        # Masks multiply (y·0 adds nothing): numpy's ``where=`` loops are ~30× slower on noisy masks.
        self.sum_y[rows] += y * unsat
        used = self.used[rows]
        used |= unsat.view(np.uint8).astype(used.dtype) << np.array(frame, used.dtype)
        if self.estimator != "sum":
            for total, value in ((self.num, weight * (y / exposure)), (self.den, weight)):
                np.add(total[rows], value, out=total[rows], where=unsat)
            w2 = weight * weight / exposure
            np.add(self.s1[rows], w2, out=self.s1[rows], where=unsat, casting="unsafe")
            np.add(self.s2[rows], w2 / exposure, out=self.s2[rows], where=unsat, casting="unsafe")

    def result(self, rows: slice, noise: NoiseModel | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Radiance (DN per unit exposure, float64), valid mask, variance (NaN without a noise model)
        and frames used, on the chunk ``rows``.

        Photosites never below their clip point get radiance 0 here; the caller puts the lower bound.
        """
        sum_h, count = self.sums(rows)
        valid = count > 0
        radiance, variance = _mean_and_variance(self.sum_y[rows], sum_h, sum_h, count, valid, noise)
        if self.estimator != "sum":
            den = self.den[rows]
            weighted = valid & (den > 0)
            r, v = _mean_and_variance(self.num[rows], den, self.s1[rows], self.s2[rows], weighted, noise)
            radiance, variance = np.where(weighted, r, radiance), np.where(weighted, v, variance)
        return radiance, valid, variance, count


def _mean_and_variance(num, den, s1, s2, where, noise):
    """``num/den`` and ``(α·L·S1 + σ_r²·S2)/den²`` (module docstring) where ``where``; 0 and NaN elsewhere.

    Arithmetic, not ``np.divide(..., where=)``: a denominator of 1 where ``where`` is false (``num`` is
    0 there) keeps every value finite, and is exact where it is true (``den + 0``).
    """
    safe = den + ~where
    radiance = num / safe * where
    if noise is None:
        return radiance, np.full(den.shape, np.nan)
    variance = (noise.dn_per_electron * np.maximum(radiance, 0.0) * s1 + noise.read_noise_dn ** 2 * s2) / (safe * safe)
    variance[~where] = np.nan
    return radiance, variance
