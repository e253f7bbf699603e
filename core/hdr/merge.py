"""Merging a RAW bracket into one linear HDR image (paper §4.2), in the raw domain.

Steps, per plane of the frame (``readers``: a photosite of the 2×2 Bayer quad, or a colour of a
linear DNG): black subtracted in float; a frame counts where its value is below the clip point
``clip_fraction · (saturation − black)`` (saturation: the nominal white or the frame's own histogram
pile-up); the radiance is an ``estimators`` weighted mean over those frames. A mosaic gives one pixel
per quad (R, mean of the greens, B): no demosaicing; a linear DNG one pixel per pixel, in its linear
camera RGB. A pixel where any plane is clipped in every frame is invalid (A = 0); its RGB is the
lower bound ``max_i clip_i / H_i``, never a plausible fill. A bracket mixes no layouts.

Frames are sorted by exposure (ties by file name and path), so the order of ``paths`` never changes
a bit of the result. Frames are read one at a time and only the previous one is kept (for the
exposure ratio and noise of each adjacent pair, ``pairs``): peak memory is about two frames plus
the accumulators, whatever the number of frames.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from ..util.errors import UrushiInputError
from ..util.progress import ProgressCallback, report
from . import pairs
from .estimators import Accumulator, NoiseModel
from .metadata import Exposure, override_for, parse_overrides
from .readers import FrameHeader, RawFrame, read_exposure_only, read_frame

DEFAULT_CLIP_FRACTION = 0.98
#: Peak memory of a merge per sample of one frame (a photosite of a mosaic, a colour sample of a linear
#: DNG), any number of frames (two frames, accumulators and the output): 51 B measured with tracemalloc
#: at 9 x 24 MP, 57 B as resident size (docs/reliability.md).
BYTES_PER_SAMPLE = 64
RATIO_TOLERANCE = 0.02

WarnCallback = Callable[[str], None]


@dataclass
class Bracket:
    """A merged bracket in the CFA-plane layout, before the half-resolution RGB step."""

    radiance: np.ndarray    # (4, h, w) float64, DN per unit relative exposure
    valid: np.ndarray       # (4, h, w) bool
    variance: np.ndarray    # (4, h, w) float64 (NaN without a noise model)
    header: FrameHeader
    noise: NoiseModel | None
    meta: dict


def _exposure_value(exposure: Exposure, iso_ref: float | None, f_ref: float | None) -> float:
    """Relative exposure ``t · (ISO/ISO_ref) · (N_ref/N)²`` (gain g of the issue: ISO and aperture)."""
    gain = 1.0
    if iso_ref is not None:
        gain *= exposure.iso / iso_ref
    if f_ref is not None:
        gain *= (f_ref / exposure.f_number) ** 2
    return exposure.time_s * gain


def _reference(values: list[float | None], what: str, names: list[str]) -> float | None:
    known = [v for v in values if v is not None]
    if known and len(known) != len(values):
        missing = [n for n, v in zip(names, values) if v is None]
        raise UrushiInputError(f"{', '.join(missing)}: no {what} in the metadata while other frames have one; "
                               f"merge frames from one camera, or pass frames that all carry it")
    return min(known) if known else None


def _check_same(first: FrameHeader, header: FrameHeader, path: Path, first_path: Path, compare_size: bool) -> None:
    if first.layout != header.layout:
        kinds = {"cfa": "a colour-filter mosaic", "linear": "a linear (demosaiced) DNG"}
        raise UrushiInputError(f"{path.name} is {kinds[header.layout]}, {first_path.name} {kinds[first.layout]}: "
                               f"a bracket cannot mix linear and mosaic frames; convert all frames the same way")
    checks = [("colour filter pattern", first.pattern, header.pattern), ("camera", first.camera, header.camera)]
    if compare_size:
        checks.insert(0, ("size", "x".join(map(str, first.shape)), "x".join(map(str, header.shape))))
    for what, a, b in checks:
        if a != b:
            raise UrushiInputError(f"{path.name}: {what} {b!r} differs from {first_path.name} ({a!r}); "
                                   f"all frames of a bracket must come from one camera, same size and mode")


def _order(paths: Sequence[str | os.PathLike], overrides: Mapping[str, float], role: str,
           min_frames: int) -> list[tuple[Path, Exposure]]:
    files = [Path(p) for p in paths]
    if len(files) < min_frames:
        raise UrushiInputError(f"{role}: {len(files)} frame(s); an HDR merge needs at least {min_frames} "
                               f"exposures of the same scene (bracket the shutter time)")
    resolved = [os.fspath(f.resolve()) for f in files]
    if len(set(resolved)) != len(resolved):
        raise UrushiInputError(f"{role}: the same file is given twice; pass each frame once")
    exposures = [read_exposure_only(f, override_for(f, overrides)) for f in files]
    # Sorting makes the result independent of the order of the arguments (bit for bit).
    return sorted(zip(files, exposures), key=lambda fe: (fe[1].time_s, fe[0].name, os.fspath(fe[0].resolve())))


def _frame_meta(frame: RawFrame, exposure_value: float, clip: np.ndarray) -> dict:
    e = frame.exposure
    return {"file": frame.path.name, "exposure_s": e.time_s, "iso": e.iso, "f_number": e.f_number,
            "exposure_source": e.source, "relative_exposure": exposure_value,
            "clip_dn": [float(c) for c in clip], "clip_from_histogram": list(frame.pileup)}


def merge_bracket(paths: Sequence[str | os.PathLike], *, role: str = "bracket", min_frames: int = 2,
                  clip_fraction: float = DEFAULT_CLIP_FRACTION, estimator: str = "sum",
                  exposures: Mapping[str, float] | Sequence[str] | None = None,
                  noise: NoiseModel | None = None, use_estimated_ratios: bool = False,
                  reference_header: tuple[FrameHeader, Path] | None = None,
                  progress: ProgressCallback | None = None, progress_span: tuple[float, float] = (0.0, 1.0),
                  warn: WarnCallback | None = None) -> Bracket:
    """Merge one bracket into CFA planes (see the module docstring); ``noise`` overrides estimation."""
    if not 0.0 < clip_fraction <= 1.0:
        raise UrushiInputError(f"clip fraction {clip_fraction}; it must be in (0, 1], e.g. 0.98")
    overrides = parse_overrides(exposures)
    frames = _order(paths, overrides, role, min_frames)
    names = [p.name for p, _ in frames]
    iso_ref = _reference([e.iso for _, e in frames], "ISO", names)
    f_ref = _reference([e.f_number for _, e in frames], "f-number", names)
    exposure_values = [_exposure_value(e, iso_ref, f_ref) for _, e in frames]
    warnings: list[str] = []

    def _warn(message: str) -> None:
        warnings.append(message)
        if warn is not None:
            warn(message)

    lo, hi = progress_span
    acc: Accumulator | None = None
    first: tuple[FrameHeader, Path] | None = reference_header
    frame_meta, ratio_meta, clips, estimated_h = [], [], [], []
    pending: tuple[np.ndarray, np.ndarray, float] | None = None
    previous: tuple[np.ndarray, np.ndarray, float] | None = None
    noise_model = noise
    noise_rows, noise_rhs = np.zeros((0, 2)), np.zeros(0)
    for k, ((path, exposure), h) in enumerate(zip(frames, exposure_values)):
        report(progress, lo + (hi - lo) * k / len(frames), f"{role}: reading {path.name} ({exposure.time_s:g} s)")
        frame = read_frame(path, exposure, BYTES_PER_SAMPLE,
                           f"{role}: merging {len(frames)} frames")
        if first is None:
            first = (frame.header, path)
        _check_same(first[0], frame.header, path, first[1], compare_size=reference_header is None or k > 0)
        if reference_header is not None and k == 0:
            first = (frame.header, path)
        if acc is None:
            acc = Accumulator(estimator, frame.planes.shape)
        clip = clip_fraction * frame.saturation
        for piled, level, white, black in zip(frame.pileup, frame.saturation, frame.header.white, frame.header.black):
            if piled:
                _warn(f"{path.name}: clips at {level + black:.0f} DN, below its nominal white {white:.0f} DN; "
                      f"using the measured clip point")
                break
        clips.append(clip)
        h_used = h
        if previous is not None:
            stats = pairs.compare(previous[0], previous[1], frame.planes, clip, h / previous[2])
            deviation = None if stats.ratio is None else stats.ratio / stats.nominal - 1.0
            ratio_meta.append({"from": names[k - 1], "to": path.name, "nominal": stats.nominal,
                               "estimated": stats.ratio, "deviation": deviation, "samples": stats.samples})
            if deviation is not None and abs(deviation) > RATIO_TOLERANCE:
                _warn(f"{path.name}: exposure ratio to {names[k - 1]} measured {stats.ratio:.4g}, EXIF says "
                      f"{stats.nominal:.4g} ({100 * deviation:+.1f} %); "
                      + ("using the measured ratio" if use_estimated_ratios else
                         "check the shutter times or use the measured ratios (--use-estimated-ratios)"))
            if noise is None:  # pooled over all pairs so far; a given model is never replaced
                noise_rows = np.concatenate([noise_rows, stats.noise_rows])
                noise_rhs = np.concatenate([noise_rhs, stats.noise_rhs])
                noise_model = pairs.fit_noise(noise_rows, noise_rhs) or noise_model
            if use_estimated_ratios:
                h_used = estimated_h[-1] * (stats.ratio if stats.ratio is not None else stats.nominal)
        estimated_h.append(h_used)
        # Accumulation lags one frame, so that the first pair's noise model is known for frame 0.
        if pending is not None:
            frame_meta[-1].update(_accumulate(acc, pending, noise_model))
        pending = (frame.planes, clip, h_used)
        frame_meta.append(_frame_meta(frame, h, clip))
        previous = (frame.planes, clip, h)
        del frame
    frame_meta[-1].update(_accumulate(acc, pending, noise_model))
    del pending, previous
    report(progress, hi, f"{role}: {len(frames)} frames merged")

    radiance, valid, variance = acc.result(noise_model)
    if use_estimated_ratios:
        # The measured chain fixes ratios only: anchor it to the EXIF times (median: robust to one bad frame).
        scale = math.exp(float(np.median(np.log(np.asarray(exposure_values) / np.asarray(estimated_h)))))
        radiance /= scale
        variance /= scale * scale
    bound = np.max(np.asarray(clips) / np.asarray(exposure_values)[:, None], axis=0)
    radiance = np.where(valid, radiance, bound[:, None, None])
    count = acc.count
    meta = {"files": names, "frames": frame_meta, "exposure_times_s": [e.time_s for _, e in frames],
            "clip_points_dn": [[float(c) for c in clip] for clip in clips],
            "clip_fraction": clip_fraction, "estimator": estimator,
            "exposure_ratios": ratio_meta, "used_estimated_ratios": bool(use_estimated_ratios),
            "iso_reference": iso_ref, "f_number_reference": f_ref,
            "unit": _unit(iso_ref, f_ref), "frames_used_per_photosite_max": int(count.max()),
            "noise": None if noise_model is None else {"dn_per_electron": noise_model.dn_per_electron,
                                                       "read_noise_dn": noise_model.read_noise_dn,
                                                       "source": noise_model.source},
            "warnings": warnings}
    if noise_model is None:
        _warn(f"{role}: too few usable photosites to estimate the noise; variance is NaN "
              f"(give read_noise_dn and dn_per_electron)")
    return Bracket(radiance=radiance, valid=valid, variance=variance, header=first[0], noise=noise_model, meta=meta)


def _accumulate(acc: Accumulator, pending: tuple[np.ndarray, np.ndarray, float],
                    noise: NoiseModel | None) -> dict:
    planes, clip, h_used = pending
    unsat = acc.add(planes, clip, h_used, noise)
    return {"saturated_fraction": float(1.0 - unsat.mean()), "relative_exposure_used": h_used}


def _unit(iso_ref: float | None, f_ref: float | None) -> str:
    parts = ["DN per second above black"]
    if iso_ref is not None:
        parts.append(f"at ISO {iso_ref:g}")
    if f_ref is not None:
        parts.append(f"f/{f_ref:g}")
    return " ".join(parts)


def to_rgb(bracket: Bracket) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(h, w, 3) float32 RGB, (h, w) bool valid and (h, w, 3) float32 variance from the planes:
    one pixel per quad of a mosaic (R, mean of the greens, B), per pixel of a linear DNG."""
    letters = bracket.header.pattern
    if bracket.header.layout == "linear":
        return (np.moveaxis(bracket.radiance, 0, -1).astype(np.float32), bracket.valid.all(axis=0),
                np.moveaxis(bracket.variance, 0, -1).astype(np.float32))
    red = letters.index("R")
    blue = letters.index("B")
    greens = [k for k, c in enumerate(letters) if c == "G"]
    r, v = bracket.radiance, bracket.variance
    rgb = np.stack([r[red], 0.5 * (r[greens[0]] + r[greens[1]]), r[blue]], axis=-1)
    var = np.stack([v[red], 0.25 * (v[greens[0]] + v[greens[1]]), v[blue]], axis=-1)
    return rgb.astype(np.float32), bracket.valid.all(axis=0), var.astype(np.float32)
