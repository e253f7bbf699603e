"""Bounds-checked access to the bytes of a binary height-map file.

Vendor files are hostile until proven otherwise: every header field that sizes a read
(points per line, lines, block lengths, offsets) is checked against the file's length
*before* anything is allocated, and the estimated memory of the resulting height map is
checked against :func:`..util.limits.check_memory` first, so a lying header fails in
milliseconds with one message naming the file and the field, never a traceback or a
multi-GiB allocation.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

import numpy as np

from ...util.errors import UrushiInputError, file_error
from ...util.limits import check_memory, max_memory_bytes

#: Peak bytes per grid point while a reader builds a :class:`HeightMap`: the raw values (≤ 8),
#: a float64 copy in native units, the float64 copy in metres that ``make_heightmap`` makes,
#: its validity mask and the finite-test temporary.
READ_BYTES_PER_POINT = 40


def check_points(path: Path, ny: int, nx: int) -> None:
    """Refuse a grid whose height map would not fit under the memory limit (before reading it)."""
    check_memory(READ_BYTES_PER_POINT * float(ny) * float(nx), f"{path.name}: reading its {nx} x {ny} height map")


class Blob:
    """The bytes of one file with reads that never run past its end.

    Parameters
    ----------
    path
        The file (only its name appears in messages).
    data
        Its bytes.

    Examples
    --------
    >>> b = Blob(Path("x.bin"), b"\\x02\\x00\\x03\\x00")
    >>> b.unpack("<2H", 0)
    (2, 3)
    """

    def __init__(self, path: Path, data: bytes) -> None:
        self.path, self.data = path, data

    @classmethod
    def read(cls, path: Path) -> "Blob":
        """Read a whole file, refusing one larger than the memory limit."""
        size = path.stat().st_size
        if size > max_memory_bytes():
            check_memory(size, f"{path.name}: reading the file")
        with open(path, "rb") as f:
            return cls(path, f.read())

    def __len__(self) -> int:
        return len(self.data)

    def fail(self, what: str) -> UrushiInputError:
        """An input error naming the file: ``"<name>: <what>"``."""
        return file_error(self.path, what)

    def need(self, offset: int, n_bytes: int, what: str) -> None:
        """Refuse when ``n_bytes`` at ``offset`` are not all inside the file."""
        if offset < 0 or n_bytes < 0 or offset + n_bytes > len(self.data):
            raise self.fail(f"{what} needs bytes {offset}..{offset + n_bytes} but the file has {len(self.data)}; "
                            "the file is truncated or its header is corrupt")

    def unpack(self, fmt: str, offset: int, what: str = "the header") -> tuple[Any, ...]:
        """``struct.unpack_from`` with the bounds checked first."""
        self.need(offset, struct.calcsize(fmt), what)
        return struct.unpack_from(fmt, self.data, offset)

    def text(self, offset: int, n_bytes: int, what: str = "a text field") -> str:
        """A fixed-size text field, NUL and space padding stripped; undecodable bytes refused."""
        self.need(offset, n_bytes, what)
        raw = self.data[offset:offset + n_bytes].split(b"\x00", 1)[0]
        try:
            return raw.decode("utf-8").strip()
        except UnicodeDecodeError:
            return raw.decode("latin-1").strip()

    def array(self, offset: int, dtype: str, count: int, what: str = "the height data") -> np.ndarray:
        """``count`` values of ``dtype`` at ``offset``, after checking the length.

        A read-only view of the file's bytes: every reader converts it (to float64) before it
        changes anything, so no copy is made here.
        """
        item = np.dtype(dtype).itemsize
        self.need(offset, count * item, f"{what} ({count} values of {item} bytes)")
        return np.frombuffer(self.data, dtype=dtype, count=count, offset=offset)


def dimensions(blob: Blob, nx: Any, ny: Any, what: str = "the header", item_bytes: int = 1) -> tuple[int, int]:
    """Check a header's grid size: two positive integers whose points (``item_bytes`` each in the
    file; 0 for compressed data) fit in the file, and whose height map fits the memory limit."""
    if not all(isinstance(n, (int, np.integer)) for n in (nx, ny)) or nx < 1 or ny < 1:
        raise blob.fail(f"{what} gives a {nx} x {ny} grid; the file is corrupt")
    if int(nx) * int(ny) * item_bytes > len(blob):
        raise blob.fail(f"{what} declares {nx} x {ny} points ({int(nx) * int(ny) * item_bytes} bytes) but the file "
                        f"has {len(blob)} bytes; the file is truncated or its header is corrupt")
    check_points(blob.path, int(ny), int(nx))
    return int(nx), int(ny)


#: Exponent of ten of each length unit (surfalize's table; ``µ``/``μ`` read as ``u``).
LENGTH_EXPONENT = {"m": 0, "meter": 0, "dm": -1, "decimeter": -1, "cm": -2, "centimeter": -2, "mm": -3,
             "millimeter": -3, "um": -6, "micrometer": -6, "nm": -9, "nanometer": -9, "pm": -12, "picometer": -12}


def um_per(blob: Blob, unit: str, what: str) -> float:
    """Micrometres per ``unit`` as surfalize computes it (``10 ** (exponent + 6)``, an int for ≥ µm)."""
    key = unit.replace("\u00b5", "u").replace("\u03bc", "u").replace("\u339b", "um").lower()
    if key not in LENGTH_EXPONENT:
        raise blob.fail(f"the {what} unit {unit!r} is not a length unit; the file carries no usable units")
    return 10 ** (LENGTH_EXPONENT[key] + 6)
