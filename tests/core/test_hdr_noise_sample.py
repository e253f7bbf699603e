"""The noise fit's sample grows with the frame (issue 17): the fitted model stays within its tolerance."""

from __future__ import annotations

import numpy as np
import pytest

from urushi.core.hdr import pairs

ALPHA, READ = 0.25, 2.0          # DN per electron (4 e-/DN) and read noise (DN), like core.synthetic.raw_bracket
CLIP, RHO = 15000.0, 8.0         # clip point (DN above black) and the exposure ratio of the pair


def _pair(shape: tuple[int, int, int], seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Frames i and j = ρ·i of a smooth scene spanning the levels, Poisson electrons plus read noise."""
    rng = np.random.default_rng(seed)
    _, h, w = shape
    level = 10.0 ** np.linspace(0.0, np.log10(0.7 * CLIP / RHO), w)[None, None, :] * np.ones(shape)
    level *= 1.0 + 0.3 * np.sin(np.arange(h) / 9.0)[None, :, None]
    out = []
    for mean in (level, RHO * level):
        y = rng.poisson(mean / ALPHA) * ALPHA + rng.normal(0.0, READ, shape)
        out.append(np.minimum(np.round(y), CLIP + 100).astype(np.float32))
    return out[0], out[1]


def _fit(y_i, y_j, samples):
    bounds = pairs.PairBounds.of(np.full((4, 1, 1), CLIP), np.full((4, 1, 1), CLIP))
    rows, rhs = pairs.noise_rows(lambda r: y_i[:, r], lambda r: y_j[:, r], y_i.shape, bounds, RHO, RHO, samples)
    return pairs.fit_noise(rows, rhs)


def test_noise_sample_is_proportional_to_the_frame():
    assert pairs.noise_samples(1_500_000) == 62_500 and pairs.noise_samples(24_000_000) == pairs.MAX_NOISE_SAMPLES
    assert pairs.noise_samples(10_000) == pairs.MIN_NOISE_SAMPLES


def test_decimated_noise_model_within_tolerance_of_the_full_sample():
    """1.4 MP of photosites: the default sample (60 000) against all of them (the cap before issue 17
    looked at 500 000). Stated tolerance (docs/benchmarks.md): gain and read noise within 5 % of the
    full sample's and of the truth, a photosite's variance α·E + σ_r² within 10 % at every level
    (worst of 15 seeds: 2.5 %, 4.4 % and 7.9 %, at the read-noise end; this is that seed)."""
    y_i, y_j = _pair((4, 600, 600), seed=0)
    full, fast = _fit(y_i, y_j, y_i.size), _fit(y_i, y_j, None)
    for model in (full, fast):
        assert model.dn_per_electron == pytest.approx(ALPHA, rel=0.05)
        assert model.read_noise_dn == pytest.approx(READ, rel=0.05)
    assert fast.dn_per_electron == pytest.approx(full.dn_per_electron, rel=0.05)
    assert fast.read_noise_dn == pytest.approx(full.read_noise_dn, rel=0.05)
    levels = np.geomspace(1.0, CLIP, 50)
    var_fast = fast.dn_per_electron * levels + fast.read_noise_dn ** 2
    var_full = full.dn_per_electron * levels + full.read_noise_dn ** 2
    assert 0.02 < np.max(np.abs(var_fast / var_full - 1.0)) < 0.10   # a subsample, not the full one
