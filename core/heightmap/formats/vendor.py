"""Readers for instrument files with fixed binary headers: Sensofar ``.plu``, Nanofocus
``.nms``, TrueMap ``.tmd`` and Veeco/Bruker (Wyko) ``.opd``.

Each reader takes heights and pitch from the file itself and computes them in micrometres
with the same arithmetic, in the same order, as surfalize 0.19.2 (GPL-3.0; the layouts
below are the ones its readers decode), so the two readings are bit-identical — that is
tested on the real files in ``tests/data/realdata`` (tests/realdata/test_vendor_formats.py).
Micrometres become metres in one place, :func:`surface_um`. Every size in a header is
checked against the file length and the memory limit before an array is allocated.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Optional

import numpy as np

from ..model import HeightMap, make_heightmap
from .binary import Blob, dimensions

_UM = 1e-6
#: Largest pitch a header may declare, µm (1 m, as ``roughness --pitch-um``): a lying header is refused
#: here, naming the file, rather than sizing the normals' stencil (an opd pitch of 2e17 m did).
MAX_STEP_UM = 1e6


def surface_um(blob: Blob, z_um: np.ndarray, step_x_um: float, step_y_um: float, fmt: str,
               extra: Optional[dict[str, Any]] = None) -> HeightMap:
    """Build the :class:`HeightMap` (metres) from heights and steps in micrometres.

    Raises UrushiInputError (naming the file) for a step that is not in (0, :data:`MAX_STEP_UM`].

    Examples
    --------
    ``surface_um(blob, z, 0.5, 0.5, "plu")`` has ``pitch == (5e-7, 5e-7)``.
    """
    for axis, step in (("x", step_x_um), ("y", step_y_um)):
        if not 0.0 < step <= MAX_STEP_UM:  # NaN fails too
            raise blob.fail(f"the {axis} pitch {step:.3g} um in its header is not in (0, {MAX_STEP_UM:g}] um; "
                            "the header is corrupt, or export the scan again (or as .x3p)")
    source = {"file": str(blob.path), "format": fmt, "height_unit": "m", "units_from": "file",
              "heights_um_as": "surfalize 0.19.2", **(extra or {})}
    z = z_um if z_um.flags.writeable else z_um.copy()
    z *= _UM  # in place: the readers hand over arrays of their own
    return make_heightmap(z, (step_x_um * _UM, step_y_um * _UM), None, source, blob.path.name)


#: Sensofar PLU: 128-byte date, 256-byte comment + 4, calibration block (yres, xres, N_tall,
#: dy_multip, mppx, mppy, …), 72-byte measurement configuration, then float32 heights in µm.
_PLU_CALIBRATION = 388
_PLU_DATA = 500
_PLU_NOT_MEASURED = 1000001


def read_plu(path: Path) -> HeightMap:
    """Sensofar ``.plu`` (confocal/interferometric): float32 heights in µm, pitch ``mppx``, ``mppy`` in µm.

    Points equal to 1000001 are not measured (NaN).
    """
    blob = Blob.read(path)
    yres, xres = blob.unpack("<2I", _PLU_CALIBRATION, "the PLU calibration block")
    mppx, mppy = blob.unpack("<2f", _PLU_CALIBRATION + 16, "the PLU calibration block")
    nx, ny = dimensions(blob, xres, yres, "the PLU calibration block", 4)
    z = blob.array(_PLU_DATA, "<f4", nx * ny).reshape(ny, nx).astype(np.float64)
    z[z == _PLU_NOT_MEASURED] = np.nan  # 1000001 is exact in float32 and float64
    return surface_um(blob, z, mppx, mppy, "plu")


_NMS_HEADER = 3468


def read_nms(path: Path) -> HeightMap:
    """Nanofocus ``.nms``: uint16 codes scaled to ``[zmin, zmax]`` (µm), pitch in nm.

    Heights are ``code / 65534 · (zmax − zmin) + zmax``, surfalize's formula (its offset
    is ``zmax`` where ``zmin`` would be expected; a constant offset, which no roughness
    measure sees).
    """
    blob = Blob.read(path)
    zmin, zmax = blob.unpack("<2d", 16, "the NMS height range")
    if not (np.isfinite(zmin) and np.isfinite(zmax) and zmin <= zmax):
        raise blob.fail(f"height range {zmin:g} .. {zmax:g} um is not a range; the file is corrupt or not an NMS file")
    nx, ny = dimensions(blob, *blob.unpack("<2I", 1368, "the NMS grid size"), "the NMS grid size", 2)
    dx, dy = blob.unpack("<2d", 1376, "the NMS pitch")
    raw = blob.array(_NMS_HEADER, "<u2", nx * ny)
    data = raw / (2 ** 16 - 2) * (zmax - zmin) + zmax
    return surface_um(blob, data.reshape(ny, nx), dx * 1e-3, dy * 1e-3, "nms")


_TMD_MAGIC = b"Binary TrueMap Data File v2.0"
_TMD_DATA = 80


def read_tmd(path: Path) -> HeightMap:
    """TrueMap ``.tmd`` v2: width, height, lengths of the scan, then float32 heights.

    The pitch is length / points per axis.
    """
    blob = Blob.read(path)
    if not blob.data.startswith(_TMD_MAGIC):
        raise blob.fail(f"not a TrueMap v2 file (it does not start with {_TMD_MAGIC.decode()!r})")
    width, height = blob.unpack("<2I", 56, "the TMD header")
    length_x, length_y = blob.unpack("<2f", 64, "the TMD header")
    nx, ny = dimensions(blob, width, height, "the TMD header", 4)
    if len(blob) - _TMD_DATA != 4 * nx * ny:
        raise blob.fail(f"holds {len(blob) - _TMD_DATA} data bytes, its header declares {nx} x {ny} float32 "
                        f"({4 * nx * ny} bytes); the file is truncated or corrupt")
    data = blob.array(_TMD_DATA, "<f4", nx * ny).reshape(ny, nx).astype(np.float64)
    return surface_um(blob, data, length_x / width, length_y / height, "tmd")


_OPD_MAGIC = b"\x01\x00Directory"
_OPD_BLOCK = 24
_OPD_TYPES = {6: "<h", 7: "<f", 8: "<d", 12: "<i"}
_OPD_ARRAYS = {1: "<u1", 2: "<i2", 4: "<f4"}
_OPD_INVALID = {2: 32767, 4: 1e38}


def _opd_blocks(blob: Blob) -> dict[str, tuple[int, int, int]]:
    """Name → (type, size, offset) of every block listed in the directory."""
    if not blob.data.startswith(_OPD_MAGIC):
        raise blob.fail("not a Wyko/Bruker OPD file (no 'Directory' block at the start)")
    _, size, _ = blob.unpack("<hlH", 18, "the OPD directory")
    n_blocks = size // _OPD_BLOCK
    blob.need(2, n_blocks * _OPD_BLOCK, f"the OPD directory of {n_blocks} blocks")
    blocks, offset = {}, 2 + n_blocks * _OPD_BLOCK
    for i in range(1, n_blocks):
        at = 2 + i * _OPD_BLOCK
        kind, length, _ = blob.unpack("<hlH", at + 16, "the OPD directory")
        if length < 0:
            raise blob.fail(f"OPD block {i} has a negative length {length}; the file is corrupt")
        blocks[blob.text(at, 16)] = (kind, length, offset)
        offset += length
    return blocks


def _opd_number(blob: Blob, blocks: dict, name: str, default: Optional[float]) -> float:
    if name not in blocks:
        if default is None:
            raise blob.fail(f"has no {name!r} block, so its scale is unknown; export the scan with its "
                            "calibration (or as .x3p)")
        return default
    kind, size, offset = blocks[name]
    if kind not in _OPD_TYPES:
        raise blob.fail(f"block {name!r} has type {kind}, not a number; the file is corrupt")
    return float(blob.unpack(_OPD_TYPES[kind], offset, f"block {name!r}")[0])


def read_opd(path: Path) -> HeightMap:
    """Veeco/Bruker Wyko ``.opd``: ``RAW_DATA`` in wavelengths/``Mult``, pitch ``Pixel_size`` (mm).

    Heights are ``raw · (Wavelength[nm] · 10⁻³) / Mult`` µm; ``dy = dx · Aspect``; raw
    32767 (int16) or 1e38 (float32) marks invalid points. The array is stored column by
    column and rotated by 90° as surfalize does.
    """
    blob = Blob.read(path)
    blocks = _opd_blocks(blob)
    if "RAW_DATA" not in blocks:
        raise blob.fail("has no RAW_DATA block; it holds no height data")
    _, size, offset = blocks["RAW_DATA"]
    rows, cols, item = blob.unpack("<3H", offset, "the RAW_DATA block")
    if item not in _OPD_ARRAYS or rows * cols * item != size - 6:
        raise blob.fail(f"RAW_DATA declares {rows} x {cols} values of {item} bytes in a block of {size} bytes; "
                        "the file is corrupt")
    dimensions(blob, cols, rows, "the RAW_DATA block", item)
    data = np.rot90(blob.array(offset + 6, _OPD_ARRAYS[item], rows * cols).reshape(rows, cols))
    invalid = data == _OPD_INVALID[item] if item in _OPD_INVALID else None
    wavelength = _opd_number(blob, blocks, "Wavelength", None) * 10 ** -3
    scale_z = wavelength / _opd_number(blob, blocks, "Mult", 1.0)
    z = data.astype("float64") * scale_z
    if invalid is not None:
        z[invalid] = np.nan
    step_x = _opd_number(blob, blocks, "Pixel_size", None) * 10 ** 3
    return surface_um(blob, z, step_x, step_x * _opd_number(blob, blocks, "Aspect", 1.0), "opd")
