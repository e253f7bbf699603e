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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from ..util.errors import UrushiInputError
from ..util.progress import ProgressCallback, report
from . import pairs
from .estimators import ESTIMATORS, Accumulator, NoiseModel, frame_bits
from .metadata import Exposure, override_for, parse_overrides
from .pairs import RatioSums
from .passes import finish, frame_pass, pair_noise
from .readers import FrameHeader, RawFrame, read_exposure_only, read_frame

DEFAULT_CLIP_FRACTION = 0.98
#: Peak memory of a merge per sample of one frame (a photosite of a mosaic, a colour sample of a linear
#: DNG), any number of frames, per estimator: two frames of uint16 and LibRaw's buffer (6 B), the sums
#: (``sum_y`` 4 B, the frame mask 1 B; the weighted estimators 24 B more) and the float32 output
#: (6 B per photosite of a mosaic, 8 B per sample of a linear DNG). Measured in ``make bench``.
BYTES_PER_SAMPLE = {"sum": 30, "debevec": 54, "inverse-variance": 54}
RATIO_TOLERANCE = 0.02

WarnCallback = Callable[[str], None]


@dataclass
class Bracket:
    """A merged bracket: RGB per output pixel (one per Bayer quad, or per pixel of a linear DNG)."""

    rgb: np.ndarray         # (h, w, 3) float32, DN per unit relative exposure
    valid: np.ndarray       # (h, w) bool: False where a plane is clipped in every frame
    variance: np.ndarray    # (h, w, 3) float32 (NaN without a noise model)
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
    """Merge one bracket into RGB (see the module docstring); ``noise`` overrides estimation."""
    if not 0.0 < clip_fraction <= 1.0:
        raise UrushiInputError(f"clip fraction {clip_fraction}; it must be in (0, 1], e.g. 0.98")
    if estimator not in ESTIMATORS:
        raise UrushiInputError(f"estimator {estimator!r}; choose one of {', '.join(ESTIMATORS)}")
    frames = _order(paths, parse_overrides(exposures), role, min_frames)
    frame_bits(len(frames))  # refuse too many frames before reading any
    names = [p.name for p, _ in frames]
    iso_ref = _reference([e.iso for _, e in frames], "ISO", names)
    f_ref = _reference([e.f_number for _, e in frames], "f-number", names)
    exposure_values = [_exposure_value(e, iso_ref, f_ref) for _, e in frames]
    run = _Run(role=role, estimator=estimator, names=names, noise=noise, estimate_noise=noise is None, warn=warn,
               use_estimated_ratios=use_estimated_ratios)
    lo, hi = progress_span
    first = reference_header
    for k, ((path, exposure), h) in enumerate(zip(frames, exposure_values)):
        report(progress, lo + (hi - lo) * k / len(frames), f"{role}: reading {path.name} ({exposure.time_s:g} s)")
        frame = read_frame(path, exposure, BYTES_PER_SAMPLE[estimator], f"{role}: merging {len(frames)} frames")
        _check_same((first or (frame.header, path))[0], frame.header, path, (first or (frame.header, path))[1],
                    compare_size=reference_header is None or k > 0)
        if first is None or (reference_header is not None and k == 0):
            first = (frame.header, path)
        if run.acc is None:
            run.acc = Accumulator(estimator, frame.y.shape, len(frames))
        run.step(frame, clip_fraction * frame.saturation, h)
        del frame
    run.last()
    report(progress, hi, f"{role}: {len(frames)} frames merged")

    scale = 1.0
    if use_estimated_ratios:
        # The measured chain fixes ratios only: anchor it to the EXIF times (median: robust to one bad frame).
        scale = math.exp(float(np.median(np.log(np.asarray(exposure_values) / np.asarray(run.acc.exposures)))))
    bound = np.max(np.asarray(run.clips) / np.asarray(exposure_values)[:, None], axis=0)
    rgb, valid, variance, most = finish(run.acc, first[0], run.noise, bound, scale)
    meta = {"files": names, "frames": run.frame_meta, "exposure_times_s": [e.time_s for _, e in frames],
            "clip_points_dn": [[float(c) for c in clip] for clip in run.clips],
            "clip_fraction": clip_fraction, "estimator": estimator,
            "exposure_ratios": run.ratio_meta, "used_estimated_ratios": bool(use_estimated_ratios),
            "iso_reference": iso_ref, "f_number_reference": f_ref,
            "unit": _unit(iso_ref, f_ref), "frames_used_per_photosite_max": most,
            "noise": None if run.noise is None else {"dn_per_electron": run.noise.dn_per_electron,
                                                     "read_noise_dn": run.noise.read_noise_dn,
                                                     "source": run.noise.source},
            "warnings": run.warnings}
    if run.noise is None:
        run.say(f"{role}: too few usable photosites to estimate the noise; variance is NaN "
                f"(give the noise model: --read-noise-dn and --dn-per-electron)")
    return Bracket(rgb=rgb, valid=valid, variance=variance, header=first[0], noise=run.noise, meta=meta)


@dataclass
class _Run:
    """The state of one bracket's merge between frames: the sums, the previous frame, the metadata.

    Frame k's pass also measures the exposure ratio of the pair (k−1, k). The ``"sum"`` estimator adds
    frame k in that same pass (its sums need no noise model and no H until the end); the weighted
    estimators add frame k−1 in a second pass once the pair's noise is known (so frame 0 is weighted
    with the first pair's noise model), and the last frame after the loop.
    """

    role: str
    estimator: str
    names: list[str]
    noise: NoiseModel | None
    estimate_noise: bool            # False where a model was given: it is never replaced
    warn: WarnCallback | None
    use_estimated_ratios: bool
    acc: Accumulator | None = None
    previous: tuple[RawFrame, np.ndarray, float] | None = None
    clips: list[np.ndarray] = field(default_factory=list)
    frame_meta: list[dict] = field(default_factory=list)
    ratio_meta: list[dict] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    noise_rows: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    noise_rhs: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def say(self, message: str) -> None:
        self.warnings.append(message)
        if self.warn is not None:
            self.warn(message)

    def step(self, frame: RawFrame, clip: np.ndarray, h: float) -> None:
        """Pass over frame k = ``len(self.clips)`` with clip points ``clip`` and EXIF exposure ``h``."""
        k, fused = len(self.clips), self.estimator == "sum"
        for piled, level, white, black in zip(frame.pileup, frame.saturation, frame.header.white, frame.header.black):
            if piled:
                self.say(f"{frame.path.name}: clips at {level + black:.0f} DN, below its nominal white {white:.0f} DN; "
                         f"using the measured clip point")
                break
        self.clips.append(clip)
        self.frame_meta.append(_frame_meta(frame, h, clip))
        h_used = h
        pair = None if self.previous is None else (self.previous[0], self.previous[1], h / self.previous[2])
        sums, below = frame_pass(self.acc, frame, k, clip, accumulate=fused, pair=pair)
        if pair is not None:
            h_used = self._pair(frame, clip, pair, sums)
            if not fused:  # the previous frame, weighted with the noise model that includes this pair
                self._accumulated(k - 1, frame_pass(self.acc, pair[0], k - 1, pair[1], accumulate=True,
                                                    noise=self.noise)[1])
        self.acc.exposures.append(h_used)
        if fused:
            self._accumulated(k, below)
        self.previous = (frame, clip, h)

    def last(self) -> None:
        """After the loop: the weighted estimators add the last frame."""
        if self.estimator != "sum":
            frame, clip, _ = self.previous
            k = len(self.clips) - 1
            self._accumulated(k, frame_pass(self.acc, frame, k, clip, accumulate=True, noise=self.noise)[1])
        self.previous = None

    def _accumulated(self, k: int, below: int) -> None:
        self.frame_meta[k].update(saturated_fraction=float(1.0 - below / self.acc.sum_y.size),
                                  relative_exposure_used=self.acc.exposures[k])

    def _pair(self, frame: RawFrame, clip: np.ndarray, pair: tuple[RawFrame, np.ndarray, float],
              sums: RatioSums) -> float:
        """Record the pair's ratio, pool its noise rows; return frame k's H as used."""
        k, nominal = len(self.clips) - 1, pair[2]
        ratio = sums.ratio()
        deviation = None if ratio is None else ratio / nominal - 1.0
        self.ratio_meta.append({"from": self.names[k - 1], "to": frame.path.name, "nominal": nominal,
                                "estimated": ratio, "deviation": deviation, "samples": sums.samples})
        if deviation is not None and abs(deviation) > RATIO_TOLERANCE:
            self.say(f"{frame.path.name}: exposure ratio to {self.names[k - 1]} measured {ratio:.4g}, EXIF says "
                     f"{nominal:.4g} ({100 * deviation:+.1f} %); "
                     + ("using the measured ratio" if self.use_estimated_ratios else
                        "check the shutter times or use the measured ratios (--use-estimated-ratios)"))
        if self.estimate_noise:  # pooled over all pairs so far
            rho = ratio if ratio is not None and ratio > 0 else nominal
            rows, rhs = pair_noise(pair[0], pair[1], frame, clip, nominal, rho)
            self.noise_rows = np.concatenate([self.noise_rows, rows])
            self.noise_rhs = np.concatenate([self.noise_rhs, rhs])
            self.noise = pairs.fit_noise(self.noise_rows, self.noise_rhs) or self.noise
        if self.use_estimated_ratios:
            return self.acc.exposures[-1] * (ratio if ratio is not None else nominal)
        return self.frame_meta[k]["relative_exposure"]


def _unit(iso_ref: float | None, f_ref: float | None) -> str:
    parts = ["DN per second above black"]
    if iso_ref is not None:
        parts.append(f"at ISO {iso_ref:g}")
    if f_ref is not None:
        parts.append(f"f/{f_ref:g}")
    return " ".join(parts)
