"""The HDR image type and its EXR files (OpenImageIO via ``core.util.oiio``, written atomically).

File layout: ``OUT.exr`` holds float32 channels R, G, B, A (A = 1 valid, 0 clipped in every frame:
RGB is then a lower bound) and the metadata: ``Software`` and ``urushi:meta`` (the JSON of
:attr:`HDRImage.meta`: frames, exposure times, clip points, white factor and region, ...), plus
``urushi:clipped_fraction`` and ``urushi:white_factor`` as plain attributes for other tools.
The per-pixel variance goes to a side file ``OUT.variance.exr`` (R, G, B): extra channels would make
Blender treat the file as a multilayer EXR instead of a plain image.
"""

from __future__ import annotations

import contextlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..util.atomic import atomic_path
from ..util.errors import UrushiInputError
from ..util.limits import check_memory
from ..util.oiio import error_text as _error_text
from ..util.results import ResultMixin, to_jsonable

META_ATTRIBUTE = "urushi:meta"
#: Reading an EXR holds its float32 pixels (4 channels counted at least) about this many times over:
#: OpenImageIO's buffer, the RGB and variance copies, the mask.
BYTES_PER_VALUE = 16
#: Urushi's own metadata is a few KiB per frame; a longer attribute is not ours.
MAX_META_CHARS = 1 << 22


def variance_path(path: str | os.PathLike) -> Path:
    """The side file of an HDR image's variance: ``name.exr`` → ``name.variance.exr``."""
    path = Path(path)
    return path.with_name(path.stem + ".variance" + (path.suffix or ".exr"))


@dataclass(frozen=True)
class HDRImage(ResultMixin):
    """A linear HDR image at half the RAW resolution (one pixel per Bayer quad).

    Attributes
    ----------
    rgb
        (H/2, W/2, 3) float32 linear camera-raw RGB: DN per second (see ``meta["unit"]``), or
        relative to the white standard when one was given.
    valid
        (H/2, W/2) bool: False where a photosite of the quad was clipped in every frame (RGB is then
        a lower bound, never a fill).
    variance
        (H/2, W/2, 3) float32 variance of ``rgb`` (NaN where no noise model was available).
    meta
        JSON-able dict: frames, exposure times, clip points, white factor and region, software, ...
    """

    rgb: np.ndarray = field(metadata={"json": False})
    valid: np.ndarray = field(metadata={"json": False})
    variance: np.ndarray = field(metadata={"json": False})
    meta: dict = field(default_factory=dict)

    @property
    def clipped_fraction(self) -> float:
        """Fraction of pixels clipped in every frame (A = 0)."""
        return float(1.0 - self.valid.mean()) if self.valid.size else 0.0

    def rgba(self) -> np.ndarray:
        """(H, W, 4) float32 with A = valid."""
        return np.concatenate([self.rgb, self.valid[..., None].astype(np.float32)], axis=-1).astype(np.float32)

    def write(self, path: str | os.PathLike, variance: bool = True) -> Path:
        """Write ``path`` (EXR, RGBA float32 + metadata) and, if ``variance``, its side file; atomically."""
        path = Path(path)
        if path.suffix.lower() != ".exr":
            raise UrushiInputError(f"{path}: HDR images are written as OpenEXR; give a file name ending in .exr")
        with contextlib.ExitStack() as stack:
            tmp = stack.enter_context(atomic_path(path))
            if variance:
                tmp_var = stack.enter_context(atomic_path(variance_path(path)))
                write_exr(tmp_var, self.variance.astype(np.float32), ("R", "G", "B"),
                           {"Software": self.meta.get("software", ""), "urushi:variance_of": path.name})
            attributes = {"Software": self.meta.get("software", ""),
                          META_ATTRIBUTE: json.dumps(to_jsonable(self.meta)),
                          "urushi:clipped_fraction": self.clipped_fraction}
            white = (self.meta.get("white") or {}).get("factor")
            if white:
                attributes["urushi:white_factor"] = " ".join(f"{v:.9g}" for v in white)
            write_exr(tmp, self.rgba(), ("R", "G", "B", "A"), attributes)
        if not variance:  # a side file of an earlier write would otherwise be read back as this one's
            variance_path(path).unlink(missing_ok=True)
        return path


def write_exr(path: Path, pixels: np.ndarray, channels: tuple[str, ...], attributes: dict[str, Any]) -> None:
    """Write float32 ``pixels`` (H, W, C), row 0 at the top, with ``channels`` and header ``attributes``
    (zip compression) to ``path`` as it is (the caller makes it atomic)."""
    from ..util.oiio import openimageio

    oiio = openimageio()
    height, width, nchannels = pixels.shape
    spec = oiio.ImageSpec(width, height, nchannels, "float")
    spec.channelnames = channels
    spec.attribute("compression", "zip")
    for key, value in attributes.items():
        spec.attribute(key, value if not isinstance(value, float) else float(value))
    out = oiio.ImageOutput.create(str(path))
    if out is None or not out.open(str(path), spec):
        raise OSError(f"{path}: OpenImageIO cannot write it: {_error_text(oiio)}")
    try:
        if not out.write_image(np.ascontiguousarray(pixels, dtype=np.float32)):
            raise OSError(f"{path}: OpenImageIO write failed: {_error_text(out)}")
    finally:
        out.close()


def _clean(value: object) -> str:
    """Text from OpenImageIO: non-UTF-8 bytes (surrogate escapes) become U+FFFD, so that the value can
    be printed and written to JSON."""
    return str(value).encode("utf-8", "surrogateescape").decode("utf-8", "replace")


def text_attribute(spec: Any, name: str) -> str | None:
    """A string attribute of an image's header, or None where it is absent, not a string or unreadable."""
    try:
        value = spec.getattribute(name)
    except Exception:  # noqa: BLE001 (a binding that cannot decode the bytes: no usable value)
        return None
    return _clean(value) if isinstance(value, str) else None


def _read_pixels(path: Path) -> tuple[np.ndarray, list[str], Any]:
    from ..util.c_stderr import c_stderr_captured
    from ..util.oiio import openimageio

    oiio = openimageio()
    if not path.is_file():
        raise UrushiInputError(f"{path}: no such file; check the path")
    # Blender's OpenImageIO lets OpenEXR print its complaints on stderr: they go into the one error line
    with c_stderr_captured() as printed:
        return _decode(oiio, path, printed)


def _reason(source: Any, printed: Any, path: Path) -> str:
    """OpenImageIO's error and what OpenEXR printed, as one text."""
    quoted = printed.said(path)
    return _error_text(source) + (f"; OpenEXR: {quoted}" if quoted else "")


def _decode(oiio: Any, path: Path, printed: Any) -> tuple[np.ndarray, list[str], Any]:
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise UrushiInputError(f"{path}: not an image OpenImageIO can read ({_reason(oiio, printed, path)}); "
                               "pass an EXR file")
    try:
        spec = inp.spec()
        if spec.deep or spec.nchannels < 1 or spec.width < 1 or spec.height < 1:
            raise UrushiInputError(f"{path}: a {'deep ' if spec.deep else ''}image of {spec.width} x {spec.height} "
                                   f"pixels and {spec.nchannels} channels; pass a flat RGB(A) EXR")
        check_memory(BYTES_PER_VALUE * spec.width * spec.height * max(spec.nchannels, 4),
                     f"reading {path.name} ({spec.width} x {spec.height} x {spec.nchannels})")
        pixels = inp.read_image(format="float")
        failure = _reason(inp, printed, path) if pixels is None else ""
    finally:
        inp.close()
    if pixels is None:
        raise UrushiInputError(f"{path}: its pixels cannot be read ({failure}); the file may be truncated or damaged")
    pixels = np.asarray(pixels, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels)
    return pixels, [_clean(name) for name in spec.channelnames], spec


def _rgb_of(pixels: np.ndarray, names: list[str]) -> np.ndarray:
    if all(c in names for c in "RGB"):
        return np.stack([pixels[..., names.index(c)] for c in "RGB"], axis=-1)
    if pixels.shape[-1] >= 3:
        return pixels[..., :3]
    return np.repeat(pixels[..., :1], 3, axis=-1)  # a grey (Y) image


def _urushi_meta(text: str | None) -> dict:
    """Urushi's metadata from its attribute; ``{}`` where it is absent or not a JSON object (another
    tool's attribute of that name, or damaged bytes: the pixels are still usable)."""
    if not text or len(text) > MAX_META_CHARS:
        return {}
    try:
        meta = json.loads(text)
    except (ValueError, RecursionError):  # JSONDecodeError, digits beyond int's limit, deep nesting
        return {}
    return meta if isinstance(meta, dict) else {}


def read(path: str | os.PathLike) -> HDRImage:
    """Read an EXR (or any float image OpenImageIO reads), whoever wrote it, as an :class:`HDRImage`.

    The A channel, where present, is the valid mask (A > 0.5); without one every pixel is valid.
    Urushi's metadata and variance side file are read where present; otherwise ``meta`` names the
    file and its channels and the variance is NaN.
    """
    path = Path(path)
    pixels, names, spec = _read_pixels(path)
    rgb = _rgb_of(pixels, names)
    valid = pixels[..., names.index("A")] > 0.5 if "A" in names else np.ones(rgb.shape[:2], dtype=bool)
    meta = _urushi_meta(text_attribute(spec, META_ATTRIBUTE))
    if not meta:
        meta = {"source_file": path.name, "channels": names, "software": text_attribute(spec, "Software") or ""}
    side = variance_path(path)
    variance = np.full(rgb.shape, np.nan, dtype=np.float32)
    if side.is_file():
        var_pixels, var_names, _ = _read_pixels(side)
        if var_pixels.shape[:2] == rgb.shape[:2]:
            variance = _rgb_of(var_pixels, var_names)
    return HDRImage(rgb=rgb.astype(np.float32), valid=valid, variance=variance, meta=meta)
