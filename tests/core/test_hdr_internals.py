"""The fast merge's building blocks against plain references (issue 17): the chunked, mask-multiplying
merge must give what a direct Σy/ΣH over the files gives, and its exact tricks must be exact."""

from __future__ import annotations

import numpy as np
import pytest

from urushi.core import hdr
from urushi.core.hdr import pairs
from urushi.core.hdr.estimators import MAX_FRAMES, frame_bits
from urushi.core.hdr.passes import chunks
from urushi.core.util.errors import UrushiInputError
from urushi.core.synthetic import raw_bracket as rb


def direct_sum_over_frames(paths, times, clip_fraction=0.98) -> tuple[np.ndarray, np.ndarray]:
    """Σy/ΣH per photosite in float64 from rawpy, and the half-resolution RGB of RGGB frames."""
    import rawpy

    sum_y = sum_h = None
    for path, t in zip(paths, times):
        with rawpy.imread(str(path)) as raw:
            y = raw.raw_image_visible.astype(np.float64) - raw.black_level_per_channel[0]
            clip = np.float32(clip_fraction * (raw.white_level - raw.black_level_per_channel[0]))
        unsat = y.astype(np.float32) < clip
        sum_y = np.where(unsat, y, 0.0) + (0.0 if sum_y is None else sum_y)
        sum_h = np.where(unsat, t, 0.0) + (0.0 if sum_h is None else sum_h)
    r = np.divide(sum_y, sum_h, out=np.zeros_like(sum_y), where=sum_h > 0)
    rgb = np.stack([r[0::2, 0::2], 0.5 * (r[0::2, 1::2] + r[1::2, 0::2]), r[1::2, 1::2]], axis=-1)
    return rgb, (sum_h[0::2, 0::2] > 0) & (sum_h[0::2, 1::2] > 0) & (sum_h[1::2, 0::2] > 0) & (sum_h[1::2, 1::2] > 0)


@pytest.mark.parametrize("frames", [3, 10], ids=["one-byte-mask", "two-byte-mask"])
def test_chunked_merge_equals_a_direct_sum_over_the_frames(tmp_path, monkeypatch, frames) -> None:
    from urushi.core.hdr import passes

    monkeypatch.setattr(passes, "CHUNK_SAMPLES", 700)   # many chunks, and a short last one
    scene = rb.highlight_radiance((46, 62), peak=3.0e4, width_px=4.0)
    times = list(np.geomspace(2e-4, 2.0, frames))
    paths = rb.write_bracket(scene, tmp_path, times, seed=frames)
    image = hdr.merge(paths)
    expected, valid = direct_sum_over_frames(paths, times)
    assert np.array_equal(image.valid, valid) and valid.mean() > 0.9
    np.testing.assert_allclose(image.rgb[valid], expected[valid], rtol=1e-6)
    assert image.meta["frames_used_per_photosite_max"] == frames


def test_chunks_cover_the_first_axis_once() -> None:
    covered = [i for s in chunks((1001, 2, 3000, 2)) for i in range(s.start, s.stop)]
    assert covered == list(range(1001))


def test_closed_form_nnls_equals_scipy() -> None:
    from scipy.optimize import nnls

    rng = np.random.default_rng(1)
    for _ in range(200):
        a = rng.normal(size=(rng.integers(3, 30), 2)) * rng.choice([1e-3, 1.0, 1e3], size=2)
        b = rng.normal(size=len(a)) * 10.0 ** rng.uniform(-2, 2)
        expected, _ = nnls(a, b)
        assert np.allclose(pairs.nnls_2(a, b), expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())


def test_exact_sum_of_integer_values_has_no_rounding() -> None:
    values = np.random.default_rng(2).integers(-512, 65535, size=1_000_003).astype(np.float32)
    assert pairs.exact_sum(values) == float(values.astype(np.int64).sum())
    assert float(values.sum()) != float(values.astype(np.int64).sum())   # plain float32 sums round


def test_float32_bounds_compare_like_the_float64_threshold() -> None:
    t = np.array([15533.000000000002, 15553.58, 0.02 * 15553.58, 1.0, 311.07160000000005])
    x = np.concatenate([np.nextafter(np.float32(t), np.float32(v)) for v in (-np.inf, np.inf)] + [np.float32(t)])
    for threshold in t:
        assert np.array_equal(x < pairs.below(np.array(threshold)), x.astype(np.float64) < threshold)
        assert np.array_equal(x > pairs.above(np.array(threshold)), x.astype(np.float64) > threshold)


def test_more_frames_than_mask_bits_is_refused() -> None:
    assert frame_bits(8) is np.uint8 and frame_bits(9) is np.uint16 and frame_bits(MAX_FRAMES) is np.uint64
    with pytest.raises(UrushiInputError, match="65 frames in one bracket; at most 64"):
        frame_bits(MAX_FRAMES + 1)
