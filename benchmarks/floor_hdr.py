"""The floor of ``hdr.merge`` (issue 17): what any merge of a RAW bracket must do, done once.

Per frame: LibRaw unpacks it (rawpy), float32 passes over the whole frame subtract black, find the
photosites below their clip point and add them to Σy and ΣH; at the end Σy/ΣH and the half-resolution RGB (R, mean
of the greens, B of each quad). No metadata, ratio or noise estimate, variance, pile-up check or
validation: the time and memory of a merge above this are what its extra work costs
(``bench_hdr`` runs both in fresh processes, interleaved).
"""

from __future__ import annotations

import numpy as np


def floor_merge(paths: list[str], exposures_s: list[float], clip_fraction: float = 0.98) -> np.ndarray:
    """(H/2, W/2, 3) float32 Σy/ΣH (DN per second) of a bracket of RGGB frames with one black and
    white level, such as ``core.synthetic.raw_bracket`` writes; ``exposures_s`` in seconds."""
    import rawpy

    sum_y = sum_h = None
    for path, t in zip(paths, exposures_s):
        with rawpy.imread(str(path)) as raw:
            y = np.subtract(raw.raw_image_visible, np.float32(raw.black_level_per_channel[0]), dtype=np.float32)
            clip = np.float32(clip_fraction * (raw.white_level - raw.black_level_per_channel[0]))
        unsat = y < clip
        if sum_y is None:
            sum_y, sum_h = np.zeros_like(y), np.zeros_like(y)
        # Masks multiply: numpy's where= loops are ~30x slower on masks that noise makes irregular.
        y *= unsat
        sum_y += y
        sum_h += unsat * np.float32(t)
        del y, unsat
    radiance = sum_y / (sum_h + (sum_h == 0))
    return np.stack([radiance[0::2, 0::2], 0.5 * (radiance[0::2, 1::2] + radiance[1::2, 0::2]),
                     radiance[1::2, 1::2]], axis=-1)

