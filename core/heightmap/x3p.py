"""ISO 25178-72 (formerly ISO 5436-2) ``.x3p`` height maps, read safely and written.

An x3p file is a ZIP holding ``main.xml`` (root ``ISO5436_2``), the point data
(``bindata/*.bin``, little-endian, X varying fastest) and optionally a valid-points
bitmask (LSB first, 1 = valid). Units are metres. Heights are ``Offset + Increment · raw``
for every Z data type (as Gwyddion's reader; for float data the increment is normally 1).

The archive is treated as hostile until proven otherwise: member names that are absolute
or contain ``..`` are refused (path traversal), nothing is extracted to disk, the declared
and the actually inflated sizes are limited in total and in compression ratio (zip bombs),
``main.xml`` may not declare a DOCTYPE or entities (entity expansion), and the data length
must match the declared matrix exactly.
"""

from __future__ import annotations

import hashlib
import os
import zipfile
import zlib
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Optional

import numpy as np

from ..util.atomic import atomic_path
from ..util.errors import UrushiInputError
from .model import HeightMap, make_heightmap

#: Largest total of inflated bytes read from one file.
MAX_BYTES = 1 << 30
#: Largest inflation ratio of a member over 1 MiB (float height data compresses ~2–10×).
MAX_RATIO = 200.0
_RATIO_FLOOR = 1 << 20
_DTYPES = {"I": "<i2", "L": "<i4", "F": "<f4", "D": "<f8"}
_NS = "http://www.opengps.eu/2008/ISO5436_2"


def _fail(path: Path, what: str) -> UrushiInputError:
    return UrushiInputError(f"{path.name}: {what}")


def _safe_name(name: str) -> bool:
    parts = name.replace("\\", "/").split("/")
    return not (name.startswith(("/", "\\")) or ".." in parts or (len(name) > 1 and name[1] == ":"))


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1].split(":")[-1]


def _find(elem: Optional[ET.Element], *names: str) -> Optional[ET.Element]:
    for name in names:
        if elem is None:
            return None
        elem = next((c for c in elem if _local(c.tag) == name), None)
    return elem


def _text(elem: Optional[ET.Element], *names: str, default: Optional[str] = None) -> Optional[str]:
    found = _find(elem, *names)
    return found.text.strip() if found is not None and found.text is not None else default


class _Reader:
    def __init__(self, path: Path, zf: zipfile.ZipFile, max_bytes: int, max_ratio: float):
        self.path, self.zf, self.budget, self.max_ratio = path, zf, max_bytes, max_ratio
        self.names = {i.filename: i for i in zf.infolist()}
        for info in zf.infolist():
            if not _safe_name(info.filename):
                raise _fail(path, f"archive member {info.filename!r} points outside the archive (path traversal); "
                                  "refusing the file")
        if sum(i.file_size for i in zf.infolist()) > max_bytes:
            raise _fail(path, f"archive inflates to more than {max_bytes} bytes; refusing it (raise max_bytes if "
                              "the file is genuine)")

    def member(self, name: str, what: str) -> bytes:
        name = name.strip().replace("\\", "/")
        if not _safe_name(name):
            raise _fail(self.path, f"{what} link {name!r} points outside the archive (path traversal); refusing the file")
        info = self.names.get(name)
        if info is None:
            raise _fail(self.path, f"{what} {name!r} is missing from the archive; the file is incomplete")
        if info.file_size > _RATIO_FLOOR and info.file_size > self.max_ratio * max(info.compress_size, 1):
            raise _fail(self.path, f"{name} inflates {info.file_size / max(info.compress_size, 1):.0f}x "
                                   f"(limit {self.max_ratio:.0f}x): looks like a zip bomb; refusing it")
        limit = min(info.file_size, self.budget)
        chunks, total = [], 0
        try:
            with self.zf.open(info) as stream:  # never trust the declared size: count what inflates
                while True:
                    block = stream.read(1 << 20)
                    if not block:
                        break
                    total += len(block)
                    if total > limit:
                        raise _fail(self.path, f"{name} inflates beyond its declared size or the {self.budget}-byte "
                                               "budget; refusing it")
                    chunks.append(block)
        except (zipfile.BadZipFile, zlib.error, EOFError) as exc:
            raise _fail(self.path, f"{name} cannot be inflated ({exc}); the file is damaged") from None
        self.budget -= total
        return b"".join(chunks)


def read(path: str | os.PathLike, max_bytes: int = MAX_BYTES, max_ratio: float = MAX_RATIO) -> HeightMap:
    """Read an x3p surface (feature type SUR) into a :class:`HeightMap` (metres).

    Raises
    ------
    UrushiInputError
        Not a ZIP, hostile content (see module docstring), a profile or point cloud instead
        of a surface, absolute X/Y axes, an unknown data type, wrong data length or checksum.
    """
    path = Path(path)
    try:
        zf = zipfile.ZipFile(path)
    except zipfile.BadZipFile:
        raise _fail(path, "not a ZIP archive, so not an x3p file; check the file") from None
    with zf:
        rd = _Reader(path, zf, max_bytes, max_ratio)
        xml = rd.member("main.xml", "main.xml")
        head = xml[:65536].lower()
        if b"<!doctype" in head or b"<!entity" in xml.lower():
            raise _fail(path, "main.xml declares a DOCTYPE or entities, which x3p never needs; refusing it")
        try:
            root = ET.fromstring(xml)
        except ET.ParseError as exc:
            raise _fail(path, f"main.xml is not valid XML ({exc}); the file is damaged") from None
        feature = _text(root, "Record1", "FeatureType")
        if feature != "SUR":
            raise _fail(path, f"feature type {feature!r} is not a surface (SUR); only areal height maps are supported")
        axes = _find(root, "Record1", "Axes")
        incr, offs = [], []
        for axis in ("CX", "CY"):
            kind = _text(axes, axis, "AxisType")
            if kind != "I":
                raise _fail(path, f"axis {axis} has AxisType {kind!r}; only incremental (I) X/Y axes are supported")
            incr.append(float(_text(axes, axis, "Increment", default="nan")))
            offs.append(float(_text(axes, axis, "Offset", default="0")))
        z_type = _text(axes, "CZ", "DataType")
        if z_type not in _DTYPES:
            raise _fail(path, f"Z data type {z_type!r} is not one of I, L, F, D")
        z_inc = float(_text(axes, "CZ", "Increment", default="1"))
        z_off = float(_text(axes, "CZ", "Offset", default="0"))
        size = [int(_text(root, "Record3", "MatrixDimension", f"Size{a}", default="0")) for a in "XYZ"]
        if size[2] != 1 or size[0] < 1 or size[1] < 1:
            raise _fail(path, f"matrix {size[0]} x {size[1]} x {size[2]}: need SizeZ = 1 (one height layer)")
        count = size[0] * size[1]
        dtype = np.dtype(_DTYPES[z_type])
        if count * dtype.itemsize > max_bytes:
            raise _fail(path, f"matrix of {count} points exceeds the {max_bytes}-byte budget; refusing it")
        link = _text(root, "Record3", "DataLink", "PointDataLink")
        mask = None
        if link is not None:
            blob = rd.member(link, "point data")
            if len(blob) != count * dtype.itemsize:
                raise _fail(path, f"{link} holds {len(blob)} bytes, the matrix needs {count * dtype.itemsize}; "
                                  "the file is damaged")
            md5 = _text(root, "Record3", "DataLink", "MD5ChecksumPointData")
            if md5 and hashlib.md5(blob).hexdigest().lower() != md5.lower():
                raise _fail(path, f"{link} does not match its MD5 checksum; the file is damaged")
            raw = np.frombuffer(blob, dtype=dtype).astype(np.float64)
            valid_link = _text(root, "Record3", "ValidPointsLink")
            if valid_link is not None:
                bits = np.unpackbits(np.frombuffer(rd.member(valid_link, "valid points"), np.uint8), bitorder="little")
                if bits.size < count:
                    raise _fail(path, f"{valid_link} has {bits.size} bits for {count} points; the file is damaged")
                mask = bits[:count].astype(bool).reshape(size[1], size[0])
        else:
            data = _find(root, "Record3", "DataList")
            if data is None:
                raise _fail(path, "Record3 has neither a PointDataLink nor a DataList; the file holds no heights")
            values = [(d.text or "").strip() for d in data if _local(d.tag) == "Datum"]
            if len(values) != count:
                raise _fail(path, f"DataList holds {len(values)} values, the matrix needs {count}")
            raw = np.array([float(v) if v else np.nan for v in values])
        z = z_off + z_inc * raw.reshape(size[1], size[0])
        source = {"file": str(path), "format": "x3p", "height_unit": "m", "z_data_type": z_type,
                  "z_increment_m": z_inc, "z_offset_m": z_off, "origin_m": offs,
                  "instrument": _text(root, "Record2", "Instrument", "Model"),
                  "valid_points_link": mask is not None}
        if not all(v > 0 for v in incr):
            raise _fail(path, f"X/Y increments {incr} must be positive lengths in metres")
        return make_heightmap(z, incr, mask, source, path.name)


def write(path: str | os.PathLike, z: np.ndarray, pitch: tuple[float, float], mask: Optional[np.ndarray] = None,
          data_type: str = "D", z_increment: float = 1.0, z_offset: float = 0.0) -> Path:
    """Write heights ``z`` (metres, rows = y) as an x3p surface, atomically.

    ``data_type`` I/L store ``round((z − z_offset) / z_increment)`` as int16/int32; F/D
    store floats (then increment 1 and offset 0 are the norm). Invalid points (``mask``
    False or NaN) get a ValidPointsLink bitmask (and NaN for float types).
    """
    z = np.asarray(z, dtype=np.float64)
    ny, nx = z.shape
    valid = np.isfinite(z) if mask is None else (np.asarray(mask, bool) & np.isfinite(z))
    dtype = np.dtype(_DTYPES[data_type])
    raw = (z - z_offset) / z_increment
    if dtype.kind == "i":
        raw = np.round(np.where(valid, raw, 0.0)).astype(dtype)
    else:
        raw = np.where(valid, raw, np.nan).astype(dtype)
    blob = raw.tobytes()
    valid_xml = ""
    valid_blob = None
    if not valid.all():
        valid_blob = np.packbits(valid.ravel().astype(np.uint8), bitorder="little").tobytes()
        valid_xml = "<ValidPointsLink>bindata/valid.bin</ValidPointsLink>"
    axis = ("<{0}><AxisType>I</AxisType><DataType>D</DataType><Increment>{1!r}</Increment>"
            "<Offset>0.0</Offset></{0}>")
    xml = (f'<?xml version="1.0" encoding="UTF-8"?>\n<p:ISO5436_2 xmlns:p="{_NS}">'
           "<Record1><Revision>ISO5436 - 2000</Revision><FeatureType>SUR</FeatureType><Axes>"
           + axis.format("CX", float(pitch[0])) + axis.format("CY", float(pitch[1]))
           + f"<CZ><AxisType>A</AxisType><DataType>{data_type}</DataType><Increment>{z_increment!r}</Increment>"
             f"<Offset>{z_offset!r}</Offset></CZ></Axes></Record1>"
           "<Record2><Instrument><Manufacturer>Urushi</Manufacturer><Model>synthetic</Model></Instrument></Record2>"
           f"<Record3><MatrixDimension><SizeX>{nx}</SizeX><SizeY>{ny}</SizeY><SizeZ>1</SizeZ></MatrixDimension>"
           f"<DataLink><PointDataLink>bindata/data.bin</PointDataLink><MD5ChecksumPointData>"
           f"{hashlib.md5(blob).hexdigest()}</MD5ChecksumPointData></DataLink>{valid_xml}</Record3>"
           "<Record4><ChecksumFile>md5checksum.hex</ChecksumFile></Record4></p:ISO5436_2>\n").encode()
    with atomic_path(path) as tmp:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("main.xml", xml)
            zf.writestr("bindata/data.bin", blob)
            if valid_blob is not None:
                zf.writestr("bindata/valid.bin", valid_blob)
            zf.writestr("md5checksum.hex", f"{hashlib.md5(xml).hexdigest()} *main.xml\n")
    return Path(path)
