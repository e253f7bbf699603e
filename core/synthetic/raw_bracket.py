"""Synthetic bracketed RAW captures (DNG, written with pidng) from a known radiance map.

The sensor model is the one ``core.hdr`` assumes, so the merge can be checked against truth:
per photosite, with the exposure ``H = t · (ISO/100) · (8/N)²``,

    electrons ~ Poisson(L · H · gain_dn_per_unit · electrons_per_dn)
    DN = round(electrons / electrons_per_dn + Normal(0, read_noise_dn) + black), clipped to [0, clip_dn]

so the mean signal above black is ``L · H · gain_dn_per_unit`` DN: at ISO 100 and f/8 the merged
radiance (DN per second) is ``gain_dn_per_unit · L``. Data are 14-bit (black 512, white 16383)
stored in 16-bit samples: pidng's ``BitsPerSample=14`` packing is broken. LibRaw refuses images
under 22 px a side. Everything is deterministic for a given ``seed``.
"""

from __future__ import annotations

import os
import tempfile
from fractions import Fraction
from pathlib import Path
from typing import Sequence

import numpy as np

from ..util.errors import UrushiInputError

BLACK_DN = 512
WHITE_DN = 16383
#: Offsets of R, G, G, B inside the 2×2 RGGB quad (row, column) and their RGB channel.
RGGB_SITES: tuple[tuple[int, int, int], ...] = ((0, 0, 0), (0, 1, 1), (1, 0, 1), (1, 1, 2))
MIN_SIDE_PX = 22


def exposure_value(exposure_s: float, iso: float = 100.0, f_number: float = 8.0) -> float:
    """Relative photographic exposure ``t · (ISO/100) · (8/N)²`` (1 at 1 s, ISO 100, f/8)."""
    return float(exposure_s) * (float(iso) / 100.0) * (8.0 / float(f_number)) ** 2


def mosaic_rggb(radiance: np.ndarray) -> np.ndarray:
    """Sample an (H, W, 3) linear RGB map on an RGGB colour filter array; (H, W) maps pass through.

    Returns the (H, W) float64 map of the radiance each photosite sees.
    """
    radiance = np.asarray(radiance, dtype=np.float64)
    if radiance.ndim == 2:
        return radiance
    if radiance.ndim != 3 or radiance.shape[2] != 3:
        raise UrushiInputError(f"radiance map of shape {radiance.shape}; pass (H, W, 3) RGB or an (H, W) CFA map")
    cfa = np.empty(radiance.shape[:2])
    for row, col, channel in RGGB_SITES:
        cfa[row::2, col::2] = radiance[row::2, col::2, channel]
    return cfa


def half_res_truth(radiance: np.ndarray) -> np.ndarray:
    """The (H/2, W/2, 3) image an exact merge must produce: R, mean of the two greens, B per quad.

    This is the layout of ``core.hdr``'s output, in units of the radiance map.
    """
    cfa = mosaic_rggb(radiance)
    h, w = cfa.shape[0] // 2 * 2, cfa.shape[1] // 2 * 2
    cfa = cfa[:h, :w]
    return np.stack([cfa[0::2, 0::2], 0.5 * (cfa[0::2, 1::2] + cfa[1::2, 0::2]), cfa[1::2, 1::2]], axis=-1)


def highlight_radiance(shape: tuple[int, int] = (64, 64), *, peak: float = 2.0e5, background: float = 1.0,
                       width_px: float = 4.0, colour: Sequence[float] = (1.0, 0.9, 0.8)) -> np.ndarray:
    """A matte background with a Gaussian specular highlight in the centre, (H, W, 3) float64.

    ``peak / background`` is the dynamic range (default 2e5); ``width_px`` the highlight's
    standard deviation in pixels; ``colour`` scales the channels (camera-raw RGB).
    """
    h, w = shape
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    r2 = (x - (w - 1) / 2.0) ** 2 + (y - (h - 1) / 2.0) ** 2
    luminance = background + peak * np.exp(-0.5 * r2 / width_px ** 2)
    return luminance[..., None] * np.asarray(colour, dtype=np.float64)


def _dng_tags(width: int, height: int, exposure_s: float, iso: float, f_number: float, camera: str,
              bits: int, samples: int):
    from pidng.core import DNGTags, Tag
    from pidng.defs import CFAPattern, DNGVersion, PhotometricInterpretation

    time = Fraction(exposure_s).limit_denominator(1_000_000)
    aperture = Fraction(f_number).limit_denominator(1000)
    make, _, model = camera.partition(" ")
    if samples == 1:  # a Bayer mosaic: one sample per photosite
        layout = [(Tag.BitsPerSample, bits), (Tag.BlackLevel, BLACK_DN), (Tag.WhiteLevel, WHITE_DN),
                  (Tag.PhotometricInterpretation, PhotometricInterpretation.Color_Filter_Array),
                  (Tag.CFARepeatPatternDim, [2, 2]), (Tag.CFAPattern, CFAPattern.RGGB)]
    else:  # a linear DNG (already demosaiced): R, G, B samples per pixel, as phones and DNG Converter write
        layout = [(Tag.BitsPerSample, [bits] * samples), (Tag.SamplesPerPixel, samples),
                  (Tag.BlackLevel, [BLACK_DN] * samples), (Tag.WhiteLevel, [WHITE_DN] * samples),
                  (Tag.PhotometricInterpretation, PhotometricInterpretation.Linear_Raw)]
    tags = DNGTags()
    for key, value in [(Tag.ImageWidth, width), (Tag.ImageLength, height), *layout,
                       (Tag.ExposureTime, [[time.numerator, time.denominator]]),
                       (Tag.FNumber, [[aperture.numerator, aperture.denominator]]),
                       (Tag.PhotographicSensitivity, [int(round(iso))]),
                       (Tag.Make, make or "Urushi"), (Tag.Model, model or "Synthetic"),
                       (Tag.DNGVersion, DNGVersion.V1_4)]:
        tags.set(key, value)
    return tags


def write_dng(data_dn: np.ndarray, path: str | os.PathLike, *, exposure_s: float, iso: float = 100.0,
              f_number: float = 8.0, camera: str = "Urushi Synthetic") -> Path:
    """Write one (H, W) uint16 CFA frame (RGGB, black 512, white 16383) as an uncompressed DNG, or an
    (H, W, 3) frame as a linear DNG (PhotometricInterpretation LinearRaw, 3 samples per pixel)."""
    from pidng.core import RAW2DNG

    data = np.ascontiguousarray(data_dn, dtype=np.uint16)
    height, width = data.shape[:2]
    samples = data.shape[2] if data.ndim == 3 else 1
    if min(height, width) < MIN_SIDE_PX:
        raise UrushiInputError(f"{height} x {width} px frame; LibRaw reads only frames of at least "
                               f"{MIN_SIDE_PX} px a side, make the radiance map larger")
    path = Path(path)
    tags = _dng_tags(width, height, exposure_s, iso, f_number, camera, 16, samples)
    # pidng appends ".dng" to a name inside a folder; write beside the target, then rename.
    with tempfile.TemporaryDirectory(dir=path.parent, prefix=".dng-") as tmp:
        writer = RAW2DNG()
        writer.options(tags, path=tmp, compress=False)
        writer.convert(data.reshape(height, width * samples), filename="frame")
        os.replace(Path(tmp) / "frame.dng", path)
    return path


def simulate_frame(cfa_radiance: np.ndarray, exposure_s: float, rng: np.random.Generator, *,
                   iso: float = 100.0, f_number: float = 8.0, gain_dn_per_unit: float = 1000.0,
                   electrons_per_dn: float = 4.0, read_noise_dn: float = 2.0,
                   clip_dn: int = WHITE_DN) -> np.ndarray:
    """One noisy uint16 frame of the sensor model in the module docstring, of the shape of ``cfa_radiance``."""
    mean_dn = cfa_radiance * (gain_dn_per_unit * exposure_value(exposure_s, iso, f_number))
    # Beyond ~1e15 electrons the photosite is far past saturation anyway; cap to keep Poisson finite.
    electrons = rng.poisson(np.minimum(mean_dn * electrons_per_dn, 1e15)).astype(np.float64)
    dn = electrons / electrons_per_dn + rng.normal(0.0, read_noise_dn, size=mean_dn.shape) + BLACK_DN
    return np.clip(np.rint(dn), 0, clip_dn).astype(np.uint16)


def write_bracket(radiance: np.ndarray, folder: str | os.PathLike, exposures_s: Sequence[float], *,
                  iso: float = 100.0, f_number: float = 8.0, seed: int = 0,
                  gain_dn_per_unit: float = 1000.0, electrons_per_dn: float = 4.0,
                  read_noise_dn: float = 2.0, clip_dn: int = WHITE_DN, prefix: str = "frame",
                  camera: str = "Urushi Synthetic", actual_exposures_s: Sequence[float] | None = None,
                  layout: str = "cfa") -> list[Path]:
    """Write a bracket of DNG frames of a static scene; return their paths (in ``exposures_s`` order).

    Parameters
    ----------
    radiance
        (H, W, 3) linear camera-raw RGB (sampled on RGGB) or an (H, W) CFA map, in arbitrary
        units ≥ 0; H and W ≥ 22. The truth of a merge is :func:`half_res_truth` of it, times
        ``gain_dn_per_unit`` (DN per second at ISO 100, f/8).
    folder
        Existing or new folder; files are ``{prefix}_{k:02d}_{t}s.dng``.
    exposures_s
        Exposure times in seconds, one frame each.
    iso, f_number
        Written to the EXIF tags and applied to the signal (gain ``ISO/100 · (8/N)²``).
    seed
        Seed of the noise; the same arguments give bit-identical files.
    gain_dn_per_unit
        Mean DN above black per unit radiance per second at ISO 100, f/8.
    electrons_per_dn
        Conversion gain (shot noise variance in DN² is ``signal / electrons_per_dn``).
    read_noise_dn
        Standard deviation of the Gaussian read noise, DN.
    clip_dn
        Where the sensor clips (≤ 16383: some cameras clip below their stated white level).
    actual_exposures_s
        What the shutter really gave (default: ``exposures_s``); the tags keep ``exposures_s``,
        as with a real camera whose times are nominal.
    layout
        ``"cfa"`` (RGGB mosaic, the default) or ``"linear"``: a linear DNG of the (H, W, 3) map, whose
        exact merge is ``radiance · gain_dn_per_unit`` at full resolution.
    """
    if layout not in ("cfa", "linear"):
        raise UrushiInputError(f"layout {layout!r}; choose 'cfa' or 'linear'")
    cfa = mosaic_rggb(radiance) if layout == "cfa" else np.asarray(radiance, dtype=np.float64)
    if layout == "linear" and (cfa.ndim != 3 or cfa.shape[2] != 3):
        raise UrushiInputError(f"radiance map of shape {cfa.shape}; a linear DNG needs (H, W, 3) RGB")
    if np.any(~np.isfinite(cfa)) or np.any(cfa < 0):
        raise UrushiInputError("radiance map has negative or non-finite values; pass linear radiance ≥ 0")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    actual = list(exposures_s) if actual_exposures_s is None else list(actual_exposures_s)
    if len(actual) != len(exposures_s):
        raise UrushiInputError(f"{len(actual)} actual exposures for {len(exposures_s)} frames; give one per frame")
    paths = []
    for k, (exposure, true_exposure) in enumerate(zip(exposures_s, actual)):
        if not (exposure > 0 and true_exposure > 0):
            raise UrushiInputError(f"exposure time {exposure} s; every exposure must be > 0")
        data = simulate_frame(cfa, true_exposure, rng, iso=iso, f_number=f_number, gain_dn_per_unit=gain_dn_per_unit,
                              electrons_per_dn=electrons_per_dn, read_noise_dn=read_noise_dn, clip_dn=clip_dn)
        name = f"{prefix}_{k:02d}_{exposure:.6g}s.dng"
        paths.append(write_dng(data, folder / name, exposure_s=exposure, iso=iso, f_number=f_number, camera=camera))
    return paths


def write_white_bracket(folder: str | os.PathLike, exposures_s: Sequence[float], *, shape: tuple[int, int] = (64, 64),
                        white_rgb: Sequence[float] = (2.0, 1.8, 1.6), seed: int = 1, **sensor) -> list[Path]:
    """A bracket (or single frame) of a uniform matte white standard of radiance ``white_rgb``.

    ``sensor`` takes the keyword arguments of :func:`write_bracket` (gain, noise, ISO, ...).
    Dividing a merge of :func:`write_bracket` by this white gives ``radiance / white_rgb``.
    """
    radiance = np.broadcast_to(np.asarray(white_rgb, dtype=np.float64), (*shape, 3))
    return write_bracket(radiance, folder, exposures_s, seed=seed, prefix=sensor.pop("prefix", "white"), **sensor)
