"""Keyence laser-confocal files: ``.vk4`` (and ``.vk3``) and ``.vk6``/``.vk7`` (a ZIP around a VK4).

Layout (as surfalize 0.19.2 decodes it, whose arithmetic is reproduced bit for bit): a
12-byte header, an offset table (measurement conditions at byte 12, height layer at 36),
the measurement conditions with ``x/y_length_per_pixel`` and ``z_length_per_digit`` in
picometres (bytes 168, 172, 176), and the height layer: width, height, bit depth, ..., a
768-byte palette, then uint16/uint32 codes. Heights are ``code · (10⁻⁶ · z_per_digit)`` µm.
"""

from __future__ import annotations

import io
import zipfile
import zlib
from pathlib import Path

from ...util.errors import UrushiInputError
from ...util.limits import check_memory
from ..model import HeightMap
from .binary import Blob, dimensions
from .vendor import surface_um

_MAGIC = (b"VK3_", b"VK4_")
_HEIGHT_OFFSET = 36
_PM_TO_UM = 10 ** -6
_DTYPES = {16: "<u2", 32: "<u4"}
_LAYER_DATA = 796


def _vk4(blob: Blob, fmt: str) -> HeightMap:
    if blob.data[:4] not in _MAGIC:
        raise blob.fail("not a Keyence VK4/VK3 file (it does not start with 'VK4_' or 'VK3_')")
    (conditions,) = blob.unpack("<I", 12, "the VK4 offset table")
    (layer,) = blob.unpack("<I", _HEIGHT_OFFSET, "the VK4 offset table")
    px, py, pz = blob.unpack("<3I", conditions + 168, "the VK4 measurement conditions")
    if not (px and py and pz):
        raise blob.fail(f"measurement conditions give a pitch of {px} x {py} pm and {pz} pm per digit; "
                        "the file carries no usable scale")
    width, height, bits, _, n_bytes = blob.unpack("<5I", layer, "the VK4 height layer")
    if bits not in _DTYPES or n_bytes != width * height * bits // 8:
        raise blob.fail(f"height layer declares {width} x {height} points of {bits} bits in {n_bytes} bytes; "
                        "the file is corrupt")
    nx, ny = dimensions(blob, width, height, "the VK4 height layer", bits // 8)
    codes = blob.array(layer + _LAYER_DATA, _DTYPES[bits], nx * ny).reshape(ny, nx)
    z = codes * (_PM_TO_UM * pz)
    return surface_um(blob, z, px * _PM_TO_UM, py * _PM_TO_UM, fmt)


def read_vk4(path: Path) -> HeightMap:
    """Keyence ``.vk4``/``.vk3``: heights and pitch from the measurement conditions (picometres)."""
    return _vk4(Blob.read(path), "vk4")


def read_vk6(path: Path) -> HeightMap:
    """Keyence ``.vk6``/``.vk7``: the ``Vk4File`` member of the ZIP, read as :func:`read_vk4`.

    The member's declared size is checked against the memory limit and its inflated size
    bounded by it, before and while it is read (no zip bombs); nothing is extracted to disk.
    """
    blob = Blob.read(path)
    try:
        with zipfile.ZipFile(io.BytesIO(blob.data)) as zf:
            try:
                info = zf.getinfo("Vk4File")
            except KeyError:
                raise blob.fail("ZIP has no 'Vk4File' member; it is not a VK6/VK7 file") from None
            check_memory(info.file_size, f"{path.name}: inflating its Vk4File member")
            with zf.open(info) as member:
                data = member.read(info.file_size + 1)
    except UrushiInputError:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError, RuntimeError, ValueError) as exc:
        raise blob.fail(f"the VK6 ZIP cannot be read ({str(exc)[:120]}); the file is truncated or corrupt") from None
    if len(data) != info.file_size:
        raise blob.fail(f"'Vk4File' inflates to more than its declared {info.file_size} bytes; the file is corrupt")
    return _vk4(Blob(path, data), "vk6")
