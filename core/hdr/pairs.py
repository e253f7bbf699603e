"""What two frames of one bracket say about each other: the real exposure ratio and the noise.

For a static scene (tripod) frame j sees ``ρ = H_j/H_i`` times the signal of frame i. EXIF times
are nominal (a "1/250 s" shutter is rarely 4.000 ms), so ρ is measured from photosites well exposed
in both: ``ρ̂ = Σ y_j / Σ y_i`` over photosites with ``y_i`` above 2 % of its clip point and predicted
below 80 % of the clip point in frame j (the selection looks at frame i only, so ``y_j`` is unbiased).

The residual ``r = y_j − ρ̂·y_i`` of a photosite below clip in both frames has variance
``α·E[y_j]·(1 + ρ) + σ_r²·(1 + ρ²)`` (α: DN per electron, σ_r: read noise in DN). Residuals are
binned by the level of the photosite's 4 neighbours in the same CFA plane (binning on the pixel's
own values would select its noise and shrink the variance), each bin gives a robust variance
(1.4826·MAD)², and :func:`fit_noise` fits (α, σ_r²) ≥ 0 to the bins of all pairs by least squares
in relative terms (:func:`nnls_2`, closed form). The merge computes both chunk by chunk while the
frames' chunks are in the cache (:func:`add_ratio_sums`); the noise looks at a subsample of rows only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .estimators import NoiseModel

WELL_EXPOSED_LOW = 0.02
WELL_EXPOSED_HIGH = 0.8
MIN_RATIO_SAMPLES = 100
#: Residuals the noise fit samples per pair: one photosite in NOISE_DECIMATION (what a 24 MP frame's
#: 500 000 are), at least MIN_NOISE_SAMPLES (the bins' medians stay within ~1 % at that count), at most
#: MAX_NOISE_SAMPLES. A fixed 500 000 made the noise model a fixed ~0.2 s per pair, most of a 1.5 MP merge.
MAX_NOISE_SAMPLES = 500_000
MIN_NOISE_SAMPLES = 60_000
NOISE_DECIMATION = 24
NOISE_BINS = 24
MIN_BIN_SAMPLES = 64


@dataclass
class RatioSums:
    """The sums behind ``ρ̂ = Σ y_j / Σ y_i``, added up chunk by chunk (:func:`add_ratio_sums`)."""

    sum_j: float = 0.0
    sum_i: float = 0.0
    samples: int = 0

    def ratio(self) -> float | None:
        """``ρ̂``, or None where fewer than :data:`MIN_RATIO_SAMPLES` photosites are well exposed in both."""
        return self.sum_j / self.sum_i if self.samples >= MIN_RATIO_SAMPLES else None


def below(threshold: np.ndarray) -> np.ndarray:
    """float32 bounds ``u`` with ``(x < u) == (x < threshold)`` for every float32 ``x``: the comparison
    of float32 data with a float64 threshold, done in float32 (no conversion of the data)."""
    t32 = np.asarray(threshold, np.float64).astype(np.float32)
    return np.where(t32 >= threshold, t32, np.nextafter(t32, np.float32(np.inf)))


def above(threshold: np.ndarray) -> np.ndarray:
    """float32 bounds ``u`` with ``(x > u) == (x > threshold)`` for every float32 ``x``."""
    t32 = np.asarray(threshold, np.float64).astype(np.float32)
    return np.where(t32 <= threshold, t32, np.nextafter(t32, np.float32(-np.inf)))


@dataclass(frozen=True)
class PairBounds:
    """The float32 comparisons of one pair (module docstring), from clips ``ci``, ``cj`` (float64, per site)."""

    predicted: np.ndarray   # y_i · ρ_nominal below 80 % of clip j
    clip_i: np.ndarray
    clip_j: np.ndarray
    low_i: np.ndarray       # y_i above 2 % of clip i

    @classmethod
    def of(cls, ci: np.ndarray, cj: np.ndarray) -> PairBounds:
        return cls(predicted=below(WELL_EXPOSED_HIGH * cj), clip_i=below(ci), clip_j=below(cj),
                   low_i=above(WELL_EXPOSED_LOW * ci))


def predicted_unsaturated(y_i: np.ndarray, y_j: np.ndarray, bounds: PairBounds, nominal: float) -> np.ndarray:
    """Below clip in both frames, and predicted below 80 % of clip in frame j from frame i alone."""
    return (y_i * nominal < bounds.predicted) & (y_i < bounds.clip_i) & (y_j < bounds.clip_j)


def add_ratio_sums(sums: RatioSums, y_i: np.ndarray, y_j: np.ndarray, bounds: PairBounds, nominal: float) -> None:
    """Add one chunk of frames i (shorter) and j (float32 DN above black; bounds per site,
    broadcastable) to ``sums``. The sums of integer DN values are exact, so chunking does not change ``ρ̂``."""
    well = predicted_unsaturated(y_i, y_j, bounds, nominal) & (y_i > bounds.low_i)
    sums.sum_j += exact_sum(np.multiply(y_j, well, dtype=np.float32))
    sums.sum_i += exact_sum(np.multiply(y_i, well, dtype=np.float32))
    sums.samples += int(np.count_nonzero(well))


def exact_sum(values: np.ndarray) -> float:
    """The sum of integer-valued float32 values of magnitude < 2^16, exactly: blocks of 256 sum below
    2^24 (exact in float32, vectorised), the block sums in float64 (exact below 2^53)."""
    flat = values.reshape(-1)
    whole = flat.size // 256 * 256
    return float(flat[:whole].reshape(-1, 256).sum(axis=1).sum(dtype=np.float64) + flat[whole:].sum(dtype=np.float64))


def noise_rows(planes_i: Callable[[np.ndarray], np.ndarray], planes_j: Callable[[np.ndarray], np.ndarray],
               shape: tuple[int, int, int], bounds: PairBounds, nominal: float,
               rho: float, samples: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """This pair's rows of the noise least-squares problem (module docstring), from a subsample of rows.

    ``planes_i(rows)``/``planes_j(rows)`` give (planes, len(rows), w) float32 DN above black of those
    plane rows, ``shape`` is (planes, h, w), ``bounds`` per plane as (planes, 1, 1). ``samples``: about
    how many photosites to look at (default :func:`noise_samples`).
    """
    # Interior rows only (the 4-neighbourhood), a subsample of rows to bound the cost on large frames.
    total = shape[0] * shape[1] * shape[2]
    step = max(1, int(np.ceil(total / (noise_samples(total) if samples is None else samples))))
    centre = np.arange(1, shape[1] - 1, step)
    if centre.size == 0 or shape[2] < 3:
        return np.zeros((0, 2)), np.zeros(0)
    both = np.concatenate([centre - 1, centre, centre + 1])
    y_i, y_j = planes_i(both), planes_j(both)
    usable = predicted_unsaturated(y_i, y_j, bounds, nominal)
    level = 0.5 * (y_j.astype(np.float64) + rho * y_i)
    n = centre.size
    up, mid, down = level[:, :n], level[:, n:2 * n], level[:, 2 * n:]
    neighbours = 0.25 * (up[..., 1:-1] + down[..., 1:-1] + mid[..., :-2] + mid[..., 2:])
    use_up, use_mid, use_down = usable[:, :n], usable[:, n:2 * n], usable[:, 2 * n:]
    inside = use_mid[..., 1:-1] & use_up[..., 1:-1] & use_down[..., 1:-1] & use_mid[..., :-2] & use_mid[..., 2:]
    residual = (y_j[:, n:2 * n, 1:-1].astype(np.float64) - rho * y_i[:, n:2 * n, 1:-1])[inside]
    return _bins(residual, neighbours[inside], rho)


def noise_samples(photosites: int) -> int:
    """Photosites the noise fit of one pair samples: ``photosites / NOISE_DECIMATION`` within
    [``MIN_NOISE_SAMPLES``, ``MAX_NOISE_SAMPLES``], so its cost grows with the frame like the rest.

    Examples
    --------
    >>> [noise_samples(n) for n in (500_000, 1_500_000, 6_000_000, 24_000_000)]
    [60000, 62500, 250000, 500000]
    """
    return int(min(MAX_NOISE_SAMPLES, max(MIN_NOISE_SAMPLES, photosites // NOISE_DECIMATION)))


def _bins(residual: np.ndarray, level: np.ndarray, rho: float) -> tuple[np.ndarray, np.ndarray]:
    """Robust variance per quantile bin of ``level``. Sorted once, every bin is a slice: the same
    bins as ``searchsorted(edges, level, "right") − 1`` (the top edge in the last bin) would give."""
    rows, rhs = [], []
    if level.size >= NOISE_BINS * MIN_BIN_SAMPLES:
        order = np.argsort(level)
        level, residual = level[order], residual[order]
        edges = np.unique(np.quantile(level, np.linspace(0.0, 1.0, NOISE_BINS + 1)))
        starts = [0, *np.searchsorted(level, edges[1:-1], side="left").tolist(), level.size]
        for lo, hi in zip(starts[:-1], starts[1:]):
            r = residual[lo:hi]
            if r.size < MIN_BIN_SAMPLES:
                continue
            var = (1.4826 * np.median(np.abs(r - np.median(r)))) ** 2
            if var <= 0:
                continue
            m = max(float(np.median(level[lo:hi])), 0.0)
            # Each bin's variance is known to a relative precision ~ 1/sqrt(n): weight accordingly.
            scale = np.sqrt(r.size) / var
            rows.append([scale * m * (1.0 + rho), scale * (1.0 + rho * rho)])
            rhs.append(scale * var)
    return np.asarray(rows, dtype=np.float64).reshape(-1, 2), np.asarray(rhs, dtype=np.float64)


def nnls_2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``argmin ‖a·x − b‖`` over ``x ≥ 0`` for a two-column ``a``, in closed form.

    With two unknowns the Karush–Kuhn–Tucker conditions leave three candidates: the unconstrained
    solution (when both are ≥ 0), or one unknown at 0 and the other its one-variable fit clipped at
    0; the feasible one with the least residual is the optimum (what ``scipy.optimize.nnls`` finds,
    without importing scipy, half of a small merge's time).

    >>> nnls_2(np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([2.0, -1.0])).tolist()
    [2.0, 0.0]
    """
    gram, rhs = a.T @ a, a.T @ b
    candidates = []
    det = gram[0, 0] * gram[1, 1] - gram[0, 1] * gram[1, 0]
    if det > 0:
        x = np.array([gram[1, 1] * rhs[0] - gram[0, 1] * rhs[1], gram[0, 0] * rhs[1] - gram[1, 0] * rhs[0]]) / det
        if np.all(x >= 0):
            candidates.append(x)
    for k in range(2):
        x = np.zeros(2)
        x[k] = max(rhs[k] / gram[k, k], 0.0) if gram[k, k] > 0 else 0.0
        candidates.append(x)
    return min(candidates, key=lambda x: float(np.sum((a @ x - b) ** 2)))


def fit_noise(rows: np.ndarray, rhs: np.ndarray) -> NoiseModel | None:
    """Non-negative least squares for (α, σ_r²) from stacked bins; None when under-determined."""
    if len(rows) < 3:
        return None
    alpha, sigma2 = nnls_2(rows, rhs)
    if alpha <= 0:
        return None
    return NoiseModel(dn_per_electron=float(alpha), read_noise_dn=float(np.sqrt(sigma2)), source="estimated")
