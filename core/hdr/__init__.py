"""HDR images from bracketed RAW photographs, normalised by a white reference (paper §4.2).

    from urushi.core import hdr
    image = hdr.merge(["a.ARW", "b.ARW", "c.ARW"], white=["w1.ARW", "w2.ARW"])
    image.rgb, image.valid, image.variance, image.meta
    image.write("sample.exr");  hdr.read("sample.exr")

Modules: ``readers`` (rawpy, raw domain), ``metadata`` (exposure time, ISO, aperture),
``estimators`` (Σy/ΣH, Debevec hat, inverse variance), ``pairs`` (exposure ratios and noise),
``merge`` (the frame-by-frame merge), ``white`` (white-reference normalisation), ``io`` (EXR).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..util.errors import UrushiInputError
from ..util.progress import ProgressCallback, report
from .estimators import ESTIMATORS, NoiseModel
from .io import HDRImage, read, variance_path
from .merge import DEFAULT_CLIP_FRACTION, WarnCallback, merge_bracket
from .metadata import override_for, parse_overrides
from .white import white_factor

__all__ = ["ESTIMATORS", "HDRImage", "NoiseModel", "merge", "read", "variance_path"]


def _check_overrides(overrides: Mapping[str, float], paths: Sequence[str | os.PathLike]) -> None:
    files = [Path(p) for p in paths]
    for key in overrides:
        if not any(override_for(f, {key: 0.0}) is not None for f in files):
            raise UrushiInputError(f"--exposure {key}: no such frame among the inputs; use a file name or "
                                   f"path given on the command line")


def _given_noise(read_noise_dn: float | None, dn_per_electron: float | None) -> NoiseModel | None:
    """The noise model the caller gives (both values, finite, read noise ≥ 0, gain > 0), or None."""
    if (read_noise_dn is None) != (dn_per_electron is None):
        raise UrushiInputError("noise model: give both the read noise (DN) and the conversion gain (DN per "
                               "electron), or neither (then they are estimated from the bracket)")
    if read_noise_dn is None:
        return None
    if not (0 <= read_noise_dn < math.inf and 0 < dn_per_electron < math.inf):  # type: ignore[operator]
        raise UrushiInputError(f"noise model: read noise {read_noise_dn} DN, gain {dn_per_electron} DN per "
                               f"electron; need a finite read noise ≥ 0 and a finite gain > 0")
    return NoiseModel(dn_per_electron=float(dn_per_electron), read_noise_dn=float(read_noise_dn), source="given")


def merge(paths: Sequence[str | os.PathLike], white: Sequence[str | os.PathLike] | None = None, *,
          clip_fraction: float = DEFAULT_CLIP_FRACTION, estimator: str = "sum",
          exposures: Mapping[str, float] | Sequence[str] | None = None,
          read_noise_dn: float | None = None, dn_per_electron: float | None = None,
          use_estimated_ratios: bool = False, white_region: float | Sequence[int] | None = None,
          progress: ProgressCallback | None = None, warn: WarnCallback | None = None) -> HDRImage:
    """Merge a RAW bracket into a linear HDR image, optionally relative to a white reference.

    Parameters
    ----------
    paths
        RAW files of one static scene (any order, at least 2), one camera, one size.
    white
        RAW files (one or more) of the matte white standard under the same light; the result is
        divided per channel by its robust mean over ``white_region``.
    clip_fraction
        A photosite counts in a frame while below ``clip_fraction · (saturation − black)``;
        saturation is the white level or the frame's measured histogram pile-up. Default 0.98.
    estimator
        ``"sum"`` (Σy/ΣH, default), ``"debevec"`` or ``"inverse-variance"`` (see ``estimators``).
    exposures
        Exposure-time overrides in seconds, ``{file: s}`` or ``["file=1/250", ...]``; files are
        matched by path or name. Frames without an override need the time in their metadata.
    read_noise_dn, dn_per_electron
        Noise model ``Var(y) = dn_per_electron · y + read_noise_dn²`` (DN²); both must be given
        to override the estimate from the bracket's frame pairs.
    use_estimated_ratios
        Use the exposure ratios measured between adjacent frames instead of the EXIF ones
        (a deviation over 2 % is warned about either way).
    white_region
        Fraction of the white image's width and height, centred (default 0.5), or
        ``(x0, y0, x1, y1)`` in output pixels (half-resolution for a mosaic, full for a linear DNG).
    progress, warn
        Callbacks for progress (fraction, message) and warnings (message).

    Returns
    -------
    HDRImage
        ``rgb`` (H/2, W/2, 3) float32 for a mosaic, (H, W, 3) for a linear DNG (``meta["layout"]``
        ``"cfa"`` or ``"linear"``), ``valid``, ``variance`` and ``meta``.

    Raises
    ------
    UrushiInputError
        Unreadable or truncated files, a single frame, mismatched frames, no exposure time, a
        non-positive override, a bracket clipped everywhere, a white reference clipped in its region,
        frames too large for the memory limit (:mod:`..limits`).
    """
    from ..version import __version__

    noise = _given_noise(read_noise_dn, dn_per_electron)
    overrides = parse_overrides(exposures)
    _check_overrides(overrides, list(paths) + list(white or []))
    options = dict(clip_fraction=clip_fraction, estimator=estimator, exposures=overrides,
                   use_estimated_ratios=use_estimated_ratios, progress=progress, warn=warn)
    bracket = merge_bracket(paths, noise=noise, progress_span=(0.0, 0.8 if white else 1.0), **options)
    rgb, valid, variance = bracket.rgb, bracket.valid, bracket.variance
    if not valid.any():
        times = bracket.meta["exposure_times_s"]
        raise UrushiInputError(f"every pixel is clipped in every frame of the bracket ({len(times)} frames, shortest "
                               f"{min(times):g} s), so no radiance can be measured; add shorter exposures, stop down "
                               f"or dim the light")
    meta = dict(bracket.meta)
    meta.update(software=f"Urushi {__version__}", layout=bracket.header.layout, pattern=bracket.header.pattern,
                camera=bracket.header.camera, raw_size=list(bracket.header.shape), white=None)
    if white:
        reference = merge_bracket(white, role="white reference", min_frames=1, noise=bracket.noise,
                                  reference_header=(bracket.header, Path(paths[0])),
                                  progress_span=(0.8, 1.0), **options)
        factor, box = white_factor(reference.rgb, reference.valid, white_region)
        rgb = (rgb / factor).astype(np.float32)
        variance = (variance / factor ** 2).astype(np.float32)
        meta["white"] = {"files": reference.meta["files"], "factor": factor.tolist(), "region": list(box),
                         "region_format": "x0 y0 x1 y1, output pixels, half-open",
                         "exposure_times_s": reference.meta["exposure_times_s"],
                         "clip_points_dn": reference.meta["clip_points_dn"], "unit_before": meta["unit"]}
        meta["unit"] = "relative to the white reference (1 = white standard)"
        meta["warnings"] = meta["warnings"] + reference.meta["warnings"]
    meta["clipped_pixels"] = int((~valid).sum())
    meta["clipped_fraction"] = float(1.0 - valid.mean())
    report(progress, 1.0, f"merged {len(meta['files'])} frames, {100 * meta['clipped_fraction']:.3g} % clipped")
    return HDRImage(rgb=rgb, valid=valid, variance=variance, meta=meta)
