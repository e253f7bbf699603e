"""Reading one RAW frame in the raw domain with rawpy (LibRaw): no ``postprocess``.

``postprocess()`` with its defaults rescales a frame whose maximum lies within 75–100 % of white
(``adjust_maximum_thr=0.75``), applies white balance and clips: exactly wrong for the short,
highlight-bearing frames. We take ``raw_image_visible`` and split it into the four photosites of
the 2×2 Bayer quad ("planes", each (H/2, W/2)), subtract each photosite's black level in float
(``black_level_per_channel`` is indexed by *colour index*, so it is looked up through
``raw_colors_visible``) and never clip negatives.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

from ..util.errors import UrushiInputError, UrushiWarning
from .metadata import Exposure, read_exposure

#: Histogram pile-up test: the top PILEUP_BINS DN values hold this many times the counts per DN
#: of the REFERENCE_BINS below them, and at least PILEUP_MIN_FRACTION of the photosites.
PILEUP_BINS = 5
REFERENCE_BINS = 64
PILEUP_RATIO = 8.0
PILEUP_MIN_FRACTION = 1e-5


@dataclass(frozen=True)
class FrameHeader:
    """What must agree between the frames of one merge, and per-frame levels."""

    shape: tuple[int, int]          # visible raw size (rows, columns)
    pattern: str                    # 2×2 CFA colours in reading order, e.g. "RGGB"
    camera: str                     # "make model" from EXIF ('' when absent)
    black: tuple[float, ...]        # per quad position (4), DN
    white: tuple[float, ...]        # nominal saturation level per quad position (4), DN


@dataclass
class RawFrame:
    """One frame: header, exposure, black-subtracted planes and the measured clip levels.

    ``planes`` is (4, H/2, W/2) float32 of ``raw − black`` in DN (float32 holds every 16-bit value
    and its difference to an integer black exactly); ``saturation`` (4,) is the level in DN above
    black where the frame really clips: the nominal white, or lower where the histogram shows a
    pile-up below it (some cameras clip below their stated white level).
    """

    path: Path
    header: FrameHeader
    exposure: Exposure
    planes: np.ndarray
    saturation: np.ndarray
    pileup: tuple[bool, ...]


@contextlib.contextmanager
def _c_stderr_captured() -> Iterator[list[str]]:
    """Collect what LibRaw prints on the C-level stderr ("File format not recognized.", "...: Unexpected
    end of file") into the yielded list, so that a bad file gives one error line that quotes it."""
    lines: list[str] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no real file descriptor 2 (embedded interpreter)
        yield lines
        return
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            lines.extend(line.strip() for line in sink.read().decode(errors="replace").splitlines() if line.strip())


def _open(path: Path):
    import rawpy

    if not path.is_file():
        raise UrushiInputError(f"{path}: no such file; check the path")
    with _c_stderr_captured() as printed:
        try:
            raw = rawpy.imread(str(path))
            raw.raw_image_visible  # noqa: B018 (forces LibRaw to unpack: truncated files fail here)
        except rawpy.LibRawError as exc:
            failure = exc
        else:
            failure = None
    said = "; ".join(line.replace(str(path), path.name) for line in printed)
    if failure is not None:
        exc = failure
        detail = exc.args[0].decode(errors="replace") if exc.args and isinstance(exc.args[0], bytes) else str(exc)
        raise UrushiInputError(f"{path.name}: not a RAW file LibRaw can read, or truncated ({type(exc).__name__}: "
                               f"{detail}{'; LibRaw: ' + said if said else ''}); pass the camera's original RAW "
                               f"files (ARW, CR2, NEF, DNG, ...)") from exc
    if said:  # a file LibRaw read despite complaints: pass the complaint on
        warnings.warn(f"{path.name}: LibRaw: {said}", UrushiWarning, stacklevel=2)
    return raw


def _pattern(raw, path: Path) -> tuple[str, np.ndarray]:
    colors = raw.raw_colors_visible
    if colors.shape[0] < 2 or colors.shape[1] < 2:
        raise UrushiInputError(f"{path.name}: image smaller than one 2x2 quad; pass a real photograph")
    quad = colors[:2, :2]
    desc = raw.color_desc.decode(errors="replace")
    letters = "".join(desc[i] if i < len(desc) else "?" for i in quad.ravel())
    # A Bayer sensor repeats its 2×2 quad; X-Trans (6×6) or foveon data do not.
    tiled = np.tile(quad, (colors.shape[0] // 2 + 1, colors.shape[1] // 2 + 1))[:colors.shape[0], :colors.shape[1]]
    if sorted(letters) != ["B", "G", "G", "R"] or not np.array_equal(tiled, colors):
        raise UrushiInputError(f"{path.name}: colour filter array {letters!r} is not a 2x2 Bayer pattern "
                               f"(RGGB, BGGR, GRBG, GBRG); this sensor cannot be merged by Urushi")
    return letters, quad


def clip_level(plane: np.ndarray, nominal: float) -> tuple[float, bool]:
    """The level (DN, raw scale) where this plane clips: ``nominal`` or a histogram pile-up below it.

    Returns the level and whether a pile-up below ``nominal`` was found.
    """
    top = int(plane.max())
    if top >= nominal or top < PILEUP_BINS + REFERENCE_BINS:
        return float(nominal), False
    hist = np.bincount(plane.ravel(), minlength=top + 1)
    pile = hist[top - PILEUP_BINS + 1:top + 1].sum()
    below = hist[top - PILEUP_BINS - REFERENCE_BINS + 1:top - PILEUP_BINS + 1].sum()
    per_bin_ratio = (pile / PILEUP_BINS) / max(below / REFERENCE_BINS, 1e-12)
    if pile >= max(16, PILEUP_MIN_FRACTION * plane.size) and per_bin_ratio >= PILEUP_RATIO:
        return float(top - PILEUP_BINS + 1), True
    return float(nominal), False


def read_frame(path: str | Path, exposure: Exposure) -> RawFrame:
    """Read one RAW file into a :class:`RawFrame` (see the module docstring).

    ``exposure`` comes from :func:`read_exposure_only` (one decision per file, used everywhere).

    Raises
    ------
    UrushiInputError
        Unreadable, truncated or non-Bayer file, or no exposure time.
    """
    path = Path(path)
    raw = _open(path)
    try:
        letters, quad = _pattern(raw, path)
        visible = raw.raw_image_visible
        shape = (int(visible.shape[0]), int(visible.shape[1]))
        rows, cols = visible.shape[0] // 2 * 2, visible.shape[1] // 2 * 2
        black_by_colour = np.asarray(raw.black_level_per_channel, dtype=np.float64)
        white_by_colour = raw.camera_white_level_per_channel
        nominal = (np.full(4, float(raw.white_level)) if white_by_colour is None
                   else np.asarray(white_by_colour, dtype=np.float64))
        planes = np.empty((4, rows // 2, cols // 2), dtype=np.float32)
        black, white, saturation, pileup = [], [], [], []
        for k, (r, c) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
            site = visible[r:rows:2, c:cols:2]
            b = float(black_by_colour[quad[r, c]])
            w = float(nominal[quad[r, c]])
            level, piled = clip_level(site, w)
            np.subtract(site, np.float32(b), out=planes[k], dtype=np.float32)
            black.append(b)
            white.append(w)
            saturation.append(level - b)
            pileup.append(piled)
    finally:
        raw.close()
    camera = " ".join(s for s in (exposure.make, exposure.model) if s)
    header = FrameHeader(shape=shape, pattern=letters, camera=camera,
                         black=tuple(black), white=tuple(white))
    return RawFrame(path=path, header=header, exposure=exposure, planes=planes,
                    saturation=np.asarray(saturation), pileup=tuple(pileup))


def read_exposure_only(path: str | Path, override_s: float | None = None) -> Exposure:
    """The exposure of a RAW file, from its EXIF tags where they are complete (cheap, to sort a
    bracket), else also from rawpy's ``other`` (which makes LibRaw unpack the pixels)."""
    path = Path(path)
    if not path.is_file():
        raise UrushiInputError(f"{path}: no such file; check the path")
    exposure = read_exposure(path, None, override_s, required=False)
    if exposure is None or exposure.iso is None or exposure.f_number is None:
        with _open(path) as raw:
            exposure = read_exposure(path, raw.other, override_s)
    return exposure
