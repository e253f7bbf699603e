"""Array height maps without units: NumPy ``.npy`` and float TIFF/EXR images.

Both need the height unit and the pitch from the user. Sizes come from the header (the
``.npy`` header, the image spec) and are checked against the file's length and the memory
limit before the data are read; every decoding failure becomes one
:class:`UrushiInputError` naming the file. Images: the first channel holds heights, an
alpha channel with value 0 marks invalid points; integer images are refused (their height
scale is unknown).
"""

from __future__ import annotations

import math
import tokenize
from pathlib import Path
from typing import Any

import numpy as np

from ...util.errors import file_error as _fail
from ...util.limits import check_memory
from ..model import HeightMap, make_heightmap, unit_factor
from .binary import READ_BYTES_PER_POINT, check_points
from .request import Request

_NPY_HEADERS = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}



def _npy_array(path: Path) -> np.ndarray:
    size = path.stat().st_size
    with open(path, "rb") as f:
        try:
            version = np.lib.format.read_magic(f)
            if version not in _NPY_HEADERS:
                raise ValueError(f"format version {version[0]}.{version[1]} (save with numpy.save)")
            shape, fortran, dtype = _NPY_HEADERS[version](f)
        # numpy tokenizes and literal-evaluates the header dict: a damaged one raises any of these
        except (ValueError, EOFError, OSError, SyntaxError, tokenize.TokenError, RecursionError) as exc:
            raise _fail(path, f"not a plain numeric .npy array ({str(exc)[:120]}); save a 2-D float array with "
                              "numpy.save") from None
        if dtype.hasobject or dtype.kind not in "fiub":
            raise _fail(path, f"not a plain numeric .npy array (it holds {dtype}); save with numpy.save of a 2-D "
                              "float array")
        if len(shape) != 2:
            raise _fail(path, f".npy holds an array of shape {shape}, need a 2-D grid (rows of heights)")
        count = math.prod(shape)
        need = count * dtype.itemsize
        if need > size - f.tell():
            raise _fail(path, f".npy header declares {shape[0]} x {shape[1]} values ({need} bytes) but the file "
                              f"holds {size - f.tell()} data bytes; the file is truncated or its header is corrupt "
                              "(save it again with numpy.save)")
        check_points(path, shape[0], shape[1])
        data = np.fromfile(f, dtype=dtype, count=count)
    return data.reshape(shape, order="F" if fortran else "C")


def read_npy(path: Path, req: Request) -> HeightMap:
    """A ``.npy`` grid in ``req.height_unit`` with pitch ``req.pitch_m``."""
    z = _npy_array(path)
    source = {"file": str(path), "format": "npy", "height_unit": req.height_unit, "dtype": str(z.dtype)}
    return make_heightmap(z.astype(np.float64) * unit_factor(req.height_unit, "height_unit"), req.pitch_m, None,
                          source, path.name)


def _oiio_error(source: Any, printed: Any, path: Path) -> str:
    """OpenImageIO's last error and what OpenEXR printed on stderr, as one short line."""
    from ...util.oiio import error_text

    quoted = printed.said(path)
    return error_text(source)[:160] + (f"; OpenEXR: {quoted}" if quoted else "")


def _image_pixels(path: Path) -> tuple[np.ndarray, Any]:
    from ...util.c_stderr import c_stderr_captured
    from ...util.oiio import openimageio

    oiio = openimageio()
    # Blender's OpenImageIO lets OpenEXR print its complaints on stderr: they go into the one error line
    with c_stderr_captured() as printed:
        return _read_pixels(oiio, path, printed)


def _read_pixels(oiio: Any, path: Path, printed: Any) -> tuple[np.ndarray, Any]:
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise _fail(path, f"OpenImageIO cannot open it ({_oiio_error(oiio, printed, path)}); check the file")
    try:
        spec = inp.spec()
        if spec.format.basetype not in (oiio.FLOAT, oiio.HALF, oiio.DOUBLE):
            raise _fail(path, f"pixel type {spec.format} is not floating point, so the height scale is unknown; "
                              "save heights as a float TIFF/EXR or use .x3p")
        if spec.width < 1 or spec.height < 1 or spec.nchannels < 1:
            raise _fail(path, f"image is {spec.width} x {spec.height} with {spec.nchannels} channels; it is corrupt")
        # float32 pixels as read, their float64 copy, then the height map of channel 0
        check_memory(spec.width * spec.height * (12.0 * spec.nchannels + READ_BYTES_PER_POINT),
                     f"{path.name}: reading its {spec.width} x {spec.height} image")
        pixels = inp.read_image(0, 0, 0, spec.nchannels, oiio.FLOAT)
        if pixels is None or inp.has_error:
            raise _fail(path, f"pixel data cannot be read ({_oiio_error(inp, printed, path)}); the file is truncated "
                              "or corrupt")
    finally:
        inp.close()
    return np.asarray(pixels, dtype=np.float64).reshape(spec.height, spec.width, spec.nchannels), spec


def read_image(path: Path, req: Request) -> HeightMap:
    """A float TIFF/EXR: channel 0 heights in ``req.height_unit``, alpha 0 = invalid; pitch ``req.pitch_m``."""
    pixels, spec = _image_pixels(path)
    alpha = spec.alpha_channel
    mask = pixels[..., alpha] > 0 if alpha > 0 else None  # channel 0 holds the heights
    source = {"file": str(path), "format": "image", "height_unit": req.height_unit, "channels": spec.nchannels,
              "pixel_type": str(spec.format)}
    return make_heightmap(pixels[..., 0] * unit_factor(req.height_unit, "height_unit"), req.pitch_m, mask, source,
                          path.name)
