"""Reading one RAW frame in the raw domain with rawpy (LibRaw): no ``postprocess``.

``postprocess()`` with its defaults rescales a frame whose maximum lies within 75–100 % of white
(``adjust_maximum_thr=0.75``), applies white balance and clips: exactly wrong for the short,
highlight-bearing frames. We take ``raw_image_visible`` in a site layout with one plane per colour
sample and subtract each plane's black level in float (one pass, never clipping negatives). Two
layouts (:data:`LAYOUTS`):

- ``"cfa"``: a 2×2 Bayer mosaic (LibRaw's flat raw); four planes, one per photosite of the quad,
  each (H/2, W/2). ``black_level_per_channel`` is indexed by *colour index*, so it is looked up
  through the colour of each quad position (``raw_pattern``, shifted by the visible area's margins).
- ``"linear"``: a linear DNG, already demosaiced (PhotometricInterpretation LinearRaw, 3 samples
  per pixel: many phones, Adobe DNG Converter's linear mode; LibRaw's "stack" raw); three planes
  R, G, B at full resolution.

Before LibRaw unpacks the pixels the frame's size is checked against the file's length (a file
cannot hold fewer than :data:`MIN_BITS_PER_SAMPLE` bits per sample, even compressed: less means its
image data was stripped or truncated) and against the memory limit; after, a frame whose samples
are all at or below black is refused (no image data).
"""

from __future__ import annotations

import contextlib
import stat
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator, Sequence

import numpy as np

from ..util.c_stderr import c_stderr_captured
from ..util.errors import UrushiInputError, UrushiWarning
from ..util.limits import check_memory
from .metadata import Exposure, read_exposure

#: Histogram pile-up test: the top PILEUP_BINS DN values hold this many times the counts per DN
#: of the REFERENCE_BINS below them, and at least PILEUP_MIN_FRACTION of the photosites.
PILEUP_BINS = 5
REFERENCE_BINS = 64
PILEUP_RATIO = 8.0
PILEUP_MIN_FRACTION = 1e-5
#: The least a RAW file can hold per sample. Lossless codecs (LJ92, Panasonic, Sony) need ≥ 1 bit per
#: photosite, and the noise of any real photograph several; 1/8 bit leaves margin for deflate-coded
#: DNGs of nearly flat frames, and still catches files whose image data was stripped or cut off.
MIN_BITS_PER_SAMPLE = 0.125
#: Quad positions (row, column) of the CFA planes, in order.
QUAD_SITES = ((0, 0), (0, 1), (1, 0), (1, 1))
#: How a per-plane vector broadcasts over a frame's ``data`` (see :class:`RawFrame`), per layout.
SITE_SHAPES = {"cfa": (1, 2, 1, 2), "linear": (1, 1, 3)}


@dataclass(frozen=True)
class FrameHeader:
    """What must agree between the frames of one merge, and per-frame levels."""

    shape: tuple[int, int]          # visible raw size (rows, columns)
    layout: str                     # "cfa" (2×2 Bayer mosaic) or "linear" (demosaiced RGB), see LAYOUTS
    pattern: str                    # colour of each plane: 2×2 CFA colours in reading order ("RGGB"), or "RGB"
    camera: str                     # "make model" from EXIF ('' when absent)
    black: tuple[float, ...]        # per plane, DN
    white: tuple[float, ...]        # nominal saturation level per plane, DN


def site_row(values: Sequence[float] | np.ndarray, layout: str, shape: tuple[int, ...],
             dtype: type = np.float64) -> np.ndarray:
    """A per-plane vector spread over one row (first index) of an array of ``shape`` in the site
    layout, contiguous: broadcasting a (1, 2, 1, 2) vector instead would make numpy's inner loops
    two elements long, several times slower."""
    row = np.broadcast_to(np.asarray(values, dtype=dtype).reshape(SITE_SHAPES[layout]), (1, *shape[1:]))
    return np.ascontiguousarray(row)


@dataclass
class RawFrame:
    """One frame: header, exposure, the samples above black and the measured clip levels.

    ``y`` is ``raw − black`` in DN, float32 (exact for 16-bit data and an integer black), in the
    *site layout* of :data:`SITE_SHAPES`: (H/2, 2, W/2, 2) for a mosaic (axes: quad row, row in the
    quad, quad column, column in the quad; plane k = 2·row + column of the quad), (H, W, 3) for a
    linear DNG. A per-plane vector ``v`` broadcasts over it as ``v.reshape(SITE_SHAPES[layout])``;
    the merge works on it in chunks of the first axis (``passes``).
    ``saturation`` (one per plane) is the level in DN above black where the frame really clips: the
    nominal white, or lower where the histogram shows a pile-up below it (some cameras clip below
    their stated white level).
    """

    path: Path
    header: FrameHeader
    exposure: Exposure
    y: np.ndarray
    saturation: np.ndarray
    pileup: tuple[bool, ...]

    def per_site(self, values: Sequence[float] | np.ndarray, dtype: type = np.float64) -> np.ndarray:
        """A per-plane vector as one row of :attr:`y` (broadcasts over it and any chunk of it)."""
        return site_row(values, self.header.layout, self.y.shape, dtype)

    def planes(self) -> np.ndarray:
        """A view with the planes first: (2, 2, H/2, W/2) for a mosaic, (3, H, W) for a linear DNG."""
        return self.y.transpose(1, 3, 0, 2) if self.header.layout == "cfa" else self.y.transpose(2, 0, 1)


def _check_file(path: Path) -> None:
    """A RAW frame must be a regular file: say what it is otherwise (never read an endless stream)."""
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise UrushiInputError(f"{path}: no such file; check the path") from None
    except OSError as exc:  # a symlink loop, a name too long, no permission
        raise UrushiInputError(f"{path}: cannot be read ({exc.strerror or exc}); pass a RAW file") from None
    if not stat.S_ISREG(mode):
        kind = "a folder" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode) else "not a regular file"
        raise UrushiInputError(f"{path}: is {kind}; pass a RAW file")


def _libraw_failure(path: Path, exc: Exception, said: str) -> UrushiInputError:
    detail = exc.args[0].decode(errors="replace") if exc.args and isinstance(exc.args[0], bytes) else str(exc)
    return UrushiInputError(f"{path.name}: not a RAW file LibRaw can read, or truncated ({type(exc).__name__}: "
                            f"{detail}{'; LibRaw: ' + said if said else ''}); pass the camera's original RAW "
                            f"files (ARW, CR2, NEF, DNG, ...)")


@contextlib.contextmanager
def _opened(path: Path, unpack: Callable[[object], None]) -> Iterator[object]:
    """rawpy's handle of ``path`` with its pixels unpacked, after ``unpack`` (a size check) was called
    on the opened handle. Everything LibRaw prints goes into the one error or warning."""
    import rawpy

    _check_file(path)
    raw = None
    with c_stderr_captured() as printed:
        try:
            raw = rawpy.RawPy()
            raw.open_file(str(path))
            unpack(raw)
            raw.unpack()  # truncated files fail here
        except rawpy.LibRawError as exc:
            failure: Exception | None = exc
        except BaseException:
            if raw is not None:
                raw.close()
            raise
        else:
            failure = None
    said = printed.said(path)
    if failure is not None:
        if raw is not None:
            raw.close()
        raise _libraw_failure(path, failure, said) from failure
    if said:  # a file LibRaw read despite complaints: pass the complaint on
        warnings.warn(f"{path.name}: LibRaw: {said}", UrushiWarning, stacklevel=3)
    try:
        yield raw
    finally:
        raw.close()


def _layout(raw) -> str:
    """``"linear"`` for LibRaw's stacked raw (several samples per pixel), else ``"cfa"``."""
    import rawpy

    return "linear" if raw.raw_type == rawpy.RawType.Stack else "cfa"


def _cfa_planes(raw, path: Path) -> tuple[str, np.ndarray, list[int]]:
    """The visible mosaic in the site layout (a view of LibRaw's buffer), its pattern and each
    plane's colour index."""
    pattern = raw.raw_pattern  # the smallest repeating colour pattern of the whole raw image
    visible = raw.raw_image_visible
    if pattern is None or pattern.shape != (2, 2) or min(visible.shape) < 2:
        shape = "no" if pattern is None else "x".join(map(str, pattern.shape))
        raise UrushiInputError(f"{path.name}: colour filter array with a {shape} pattern, not a 2x2 Bayer "
                               f"pattern (RGGB, BGGR, GRBG, GBRG); this sensor cannot be merged by Urushi")
    top, left = raw.sizes.top_margin, raw.sizes.left_margin
    colours = [int(pattern[(top + r) % 2, (left + c) % 2]) for r, c in QUAD_SITES]
    desc = raw.color_desc.decode(errors="replace")
    letters = "".join(desc[i] if i < len(desc) else "?" for i in colours)
    if sorted(letters) != ["B", "G", "G", "R"]:
        raise UrushiInputError(f"{path.name}: colour filter array {letters!r} is not a 2x2 Bayer pattern "
                               f"(RGGB, BGGR, GRBG, GBRG); this sensor cannot be merged by Urushi")
    rows, cols = visible.shape[0] // 2 * 2, visible.shape[1] // 2 * 2
    return letters, visible[:rows, :cols].reshape(rows // 2, 2, cols // 2, 2), colours


def _linear_planes(raw, path: Path) -> tuple[str, np.ndarray, list[int]]:
    """The R, G, B samples of a linear DNG (a view: LibRaw keeps 4 per pixel, the 4th unused)."""
    desc = raw.color_desc.decode(errors="replace")[:raw.num_colors]
    if desc != "RGB":
        raise UrushiInputError(f"{path.name}: a linear (demosaiced) RAW with colours {desc!r}; only linear "
                               f"DNGs of R, G, B samples can be merged")
    return desc, raw.raw_image_visible[..., :3], [0, 1, 2]


#: layout → (planes reader, samples per visible pixel).
LAYOUTS: dict[str, tuple[Callable[[object, Path], tuple[str, np.ndarray, list[int]]], int]] = {
    "cfa": (_cfa_planes, 1), "linear": (_linear_planes, 3)}


def clip_level(top_values: np.ndarray, size: int, nominal: float, top: int) -> tuple[float, bool]:
    """The level (DN, raw scale) where a plane clips: ``nominal`` or a histogram pile-up below it.

    ``top`` is the plane's maximum, ``size`` its number of samples and ``top_values`` its samples
    within the top ``PILEUP_BINS + REFERENCE_BINS`` DN (only those are histogrammed). Returns the
    level and whether a pile-up below ``nominal`` was found.
    """
    if top >= nominal or top < PILEUP_BINS + REFERENCE_BINS:
        return float(nominal), False
    low = top - PILEUP_BINS - REFERENCE_BINS + 1
    hist = np.bincount(top_values.astype(np.int64) - low, minlength=PILEUP_BINS + REFERENCE_BINS)
    pile = hist[REFERENCE_BINS:].sum()
    below = hist[:REFERENCE_BINS].sum()
    per_bin_ratio = (pile / PILEUP_BINS) / max(below / REFERENCE_BINS, 1e-12)
    if pile >= max(16, PILEUP_MIN_FRACTION * size) and per_bin_ratio >= PILEUP_RATIO:
        return float(top - PILEUP_BINS + 1), True
    return float(nominal), False


def _clip_levels(data: np.ndarray, layout: str, white: list[float], tops: list[int]) -> list[tuple[float, bool]]:
    """:func:`clip_level` of every plane, from one comparison pass over the whole frame: the samples
    within the top DN of their plane are few, and are found with their plane in one ``nonzero``."""
    span = PILEUP_BINS + REFERENCE_BINS
    checked = [span <= top < w for top, w in zip(tops, white)]
    size = data.size // len(tops)
    if not any(checked):
        return [clip_level(np.zeros(0, data.dtype), size, w, top) for w, top in zip(white, tops)]
    lows = [top - span + 1 if check else np.iinfo(data.dtype).max for top, check in zip(tops, checked)]
    coords = np.nonzero(data >= site_row(lows, layout, data.shape, data.dtype))
    values = data[coords]
    plane = coords[1] * 2 + coords[3] if layout == "cfa" else coords[2]
    return [clip_level(values[plane == k] if check else values[:0], size, w, top)
            for k, (w, top, check) in enumerate(zip(white, tops, checked))]


def _size_check(path: Path, bytes_per_sample: float, what: str) -> Callable[[object], None]:
    """Before unpacking (LibRaw knows the size, not yet the layout: one sample per pixel assumed, a
    lower bound): the file must be long enough for its size, the merge within the memory limit."""

    def check(raw) -> None:
        sizes = raw.sizes
        pixels = sizes.raw_height * sizes.raw_width
        length = path.stat().st_size
        if 8 * length < MIN_BITS_PER_SAMPLE * pixels:
            raise UrushiInputError(f"{path.name}: {length} bytes cannot hold its {sizes.raw_width} x "
                                   f"{sizes.raw_height} image: the image data is missing or the file is "
                                   f"truncated; pass the camera's original file")
        check_memory(bytes_per_sample * pixels, f"{what} ({path.name}: {sizes.width} x {sizes.height})")

    return check


def read_frame(path: str | Path, exposure: Exposure, bytes_per_sample: float = 0.0,
               what: str = "reading") -> RawFrame:
    """Read one RAW file into a :class:`RawFrame` (see the module docstring).

    ``exposure`` comes from :func:`read_exposure_only` (one decision per file, used everywhere);
    ``bytes_per_sample`` is the caller's peak memory per sample, checked against the limit before
    the pixels are unpacked (``what`` names the step in the message).

    Raises
    ------
    UrushiInputError
        Unreadable, truncated, non-Bayer or empty (all at black) file, too large for the memory limit.
    """
    path = Path(path)
    with _opened(path, unpack=_size_check(path, bytes_per_sample, what)) as raw:
        layout = _layout(raw)
        reader, samples = LAYOUTS[layout]
        shape = tuple(int(n) for n in raw.raw_image_visible.shape[:2])
        if samples > 1:  # the check before unpacking counted one sample per pixel
            check_memory(bytes_per_sample * samples * shape[0] * shape[1],
                         f"{what} ({path.name}: {shape[1]} x {shape[0]} x {samples})")
        letters, data, colours = reader(raw, path)
        black_by_colour = np.asarray(raw.black_level_per_channel, dtype=np.float64)
        white_by_colour = raw.camera_white_level_per_channel
        nominal = (np.full(4, float(raw.white_level)) if white_by_colour is None
                   else np.asarray(white_by_colour, dtype=np.float64))
        black = [float(black_by_colour[c]) for c in colours]
        white = [float(nominal[c]) for c in colours]
        # Reduce the outer axis first (row by row, vectorised), then the small rest: a multi-axis max
        # over the strided view is ~10× slower.
        tops = [int(t) for t in data.max(axis=0).max(axis=1 if layout == "cfa" else 0).ravel()]
        if max(t - b for t, b in zip(tops, black)) <= 0:
            raise UrushiInputError(f"{path.name}: no image data: every sample is at or below the black level "
                                   f"({min(black):g} DN); pass a frame that was exposed")
        levels = _clip_levels(data, layout, white, tops)
        site_black = site_row(black, layout, data.shape, np.float32)
        # float32 holds every 16-bit value and its difference to an integer black exactly.
        y = np.subtract(data, site_black, dtype=np.float32)  # a copy: LibRaw's buffer is freed on close
    camera = " ".join(s for s in (exposure.make, exposure.model) if s)
    header = FrameHeader(shape=shape, layout=layout, pattern=letters, camera=camera,
                         black=tuple(black), white=tuple(white))
    return RawFrame(path=path, header=header, exposure=exposure, y=y,
                    saturation=np.asarray([level - b for (level, _), b in zip(levels, black)]),
                    pileup=tuple(piled for _, piled in levels))


def read_exposure_only(path: str | Path, override_s: float | None = None) -> Exposure:
    """The exposure of a RAW file, from its EXIF tags where they are complete (cheap, to sort a
    bracket), else also from rawpy's ``other`` (LibRaw's parse of the header, no unpacking)."""
    path = Path(path)
    _check_file(path)
    exposure = read_exposure(path, None, override_s, required=False)
    if exposure is None or exposure.iso is None or exposure.f_number is None:
        with _opened(path, unpack=_size_check(path, 0.0, "reading")) as raw:  # ``other`` unpacks
            exposure = read_exposure(path, raw.other, override_s)
    return exposure
