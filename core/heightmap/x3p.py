"""ISO 25178-72 (formerly ISO 5436-2) ``.x3p`` height maps, read safely and written.

An x3p file is a ZIP holding ``main.xml`` (root ``ISO5436_2``), the point data
(``bindata/*.bin``, little-endian, X varying fastest) and optionally a valid-points
bitmask (LSB first, 1 = valid). Units are metres. Heights are ``Offset + Increment · raw``
for every Z data type (as Gwyddion's reader; for float data the increment is normally 1).

Where the valid-points mask lives: ISO 25178-72 (and the OpenGPS samples) put
``ValidPointsLink`` and ``MD5ChecksumValidPoints`` inside ``Record3/DataLink``. Urushi 0.1.0
wrote ``Record3/ValidPointsLink`` instead; that place is still read (the standard one
wins), and the writer now uses the standard one.

Layout: ``main.xml`` at the root or inside one folder that holds every member (x3ptools
writes ``sample-land/main.xml``); links are relative to that folder. macOS metadata
(``__MACOSX/…``, ``.DS_Store``, ``._*``) is ignored.

The archive is treated as hostile until proven otherwise: member names that are absolute
or contain ``..`` are refused (path traversal), as are two ``main.xml``; nothing is extracted
to disk; the declared and the actually inflated sizes are limited in total, in compression
ratio (zip bombs) and against the memory limit (:mod:`..util.limits`) before anything is
allocated; encrypted, Deflate64 or damaged members are refused; ``main.xml`` is parsed by
expat with handlers that refuse any DOCTYPE and entity declaration in whatever encoding the
file declares (UTF-16 included), so no entity is ever expanded; numbers are checked.
"""

from __future__ import annotations

import hashlib
import math
import os
import zipfile
import zlib
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Optional
from xml.parsers import expat

import numpy as np

from ..util.atomic import atomic_path
from ..util.errors import file_error as _fail
from ..util.limits import check_memory
from .model import HeightMap, make_heightmap

#: Largest total of inflated bytes read from one file.
MAX_BYTES = 1 << 30
#: Largest inflation ratio of a member over 1 MiB (float height data compresses ~2–10×).
MAX_RATIO = 200.0
_RATIO_FLOOR = 1 << 20
_DTYPES = {"I": "<i2", "L": "<i4", "F": "<f4", "D": "<f8"}
_NS = "http://www.opengps.eu/2008/ISO5436_2"
#: Bytes per point while reading (raw data, float64 heights, mask, the HeightMap copy).
_READ_BYTES_PER_POINT = 40



def _safe_name(name: str) -> bool:
    parts = name.replace("\\", "/").split("/")
    return not (name.startswith(("/", "\\")) or ".." in parts or (len(name) > 1 and name[1] == ":"))


def _macos_metadata(name: str) -> bool:
    base = name.rstrip("/").rsplit("/", 1)[-1]
    return name.startswith("__MACOSX/") or base == ".DS_Store" or base.startswith("._")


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


class _Refused(Exception):
    """Raised inside an expat handler: the document declares what x3p never needs."""


def parse_xml(data: bytes) -> ET.Element:
    """Parse XML ``data`` with expat, refusing every DOCTYPE and entity declaration.

    The refusal sits in expat's declaration handlers, so it holds in any encoding expat
    reads (UTF-8, UTF-16 with or without BOM, Latin-1) and wherever the DOCTYPE stands (after
    a long comment too); an undeclared entity reference is an XML error. Tags keep their
    namespace as ``uri}local``.

    Raises
    ------
    ValueError
        The XML declares a DOCTYPE or entity ("DOCTYPE …") or is not well-formed.

    Examples
    --------
    >>> parse_xml(b"<a><b>1</b></a>").find("b").text
    '1'
    """
    builder = ET.TreeBuilder()
    parser = expat.ParserCreate(namespace_separator="}")

    def refuse(*_args: object) -> None:
        raise _Refused("main.xml declares a DOCTYPE or entities, which x3p never needs; refusing it")

    parser.StartDoctypeDeclHandler = refuse
    parser.EntityDeclHandler = refuse
    parser.UnparsedEntityDeclHandler = refuse
    parser.NotationDeclHandler = refuse
    parser.ExternalEntityRefHandler = refuse
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    parser.StartElementHandler = builder.start
    parser.EndElementHandler = builder.end
    parser.CharacterDataHandler = builder.data
    parser.buffer_text = True
    try:
        parser.Parse(data, True)
        return builder.close()
    except _Refused as exc:
        raise ValueError(str(exc)) from None
    except (expat.ExpatError, ET.ParseError, AssertionError) as exc:  # AssertionError: TreeBuilder misuse
        raise ValueError(f"main.xml is not valid XML ({exc}); the file is damaged") from None


def _number(path: Path, text: Optional[str], what: str, kind: type = float) -> float:
    if text is None:
        raise _fail(path, f"{what} is missing; the file is damaged")
    try:
        value = kind(text)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise _fail(path, f"{what} is {text!r}, not a number; the file is damaged") from None
    if not math.isfinite(value):
        raise _fail(path, f"{what} is {text!r}, not a finite number; the file is damaged")
    return value


class _Reader:
    def __init__(self, path: Path, zf: zipfile.ZipFile, max_bytes: int, max_ratio: float):
        self.path, self.zf, self.budget, self.max_ratio = path, zf, max_bytes, max_ratio
        infos = zf.infolist()
        for info in infos:
            if not _safe_name(info.filename):
                raise _fail(path, f"archive member {info.filename!r} points outside the archive (path traversal); "
                                  "refusing the file")
        infos = [i for i in infos if not _macos_metadata(i.filename)]
        if sum(i.file_size for i in infos) > max_bytes:
            raise _fail(path, f"archive inflates to more than {max_bytes} bytes; refusing it (raise max_bytes if "
                              "the file is genuine)")
        self.names = {i.filename: i for i in infos}
        self.prefix = self._prefix([i.filename for i in infos if not i.is_dir()])

    def _prefix(self, files: list[str]) -> str:
        """The folder holding main.xml: '' (root) or one common top-level folder ``X/``."""
        mains = [n for n in files if n.rsplit("/", 1)[-1] == "main.xml"]
        if len(mains) > 1:
            raise _fail(self.path, f"the archive holds {len(mains)} main.xml ({', '.join(mains[:3])}); which one "
                                   "is meant is ambiguous, so the file is refused")
        if not mains or mains[0] == "main.xml":
            return ""
        prefix = mains[0][:-len("main.xml")]
        if prefix.count("/") != 1 or any(not n.startswith(prefix) for n in files):
            raise _fail(self.path, f"main.xml lies in {prefix!r}, but x3p needs it at the root or in one folder that "
                                   "holds every member; the file is refused")
        return prefix

    def member(self, name: str, what: str) -> bytes:
        name = name.strip().replace("\\", "/")
        if not _safe_name(name):
            raise _fail(self.path, f"{what} link {name!r} points outside the archive (path traversal); refusing the file")
        info = self.names.get(self.prefix + name)
        if info is None:
            raise _fail(self.path, f"{what} {name!r} is missing from the archive; the file is incomplete")
        if info.flag_bits & 0x1:
            raise _fail(self.path, f"{name} is encrypted; x3p members are never encrypted, save the file unencrypted")
        if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
            raise _fail(self.path, f"{name} uses ZIP compression method {info.compress_type} (only stored and "
                                   "Deflate are read); re-save the file with a standard ZIP tool")
        if info.file_size > _RATIO_FLOOR and info.file_size > self.max_ratio * max(info.compress_size, 1):
            raise _fail(self.path, f"{name} inflates {info.file_size / max(info.compress_size, 1):.0f}x "
                                   f"(limit {self.max_ratio:.0f}x): looks like a zip bomb; refusing it")
        limit = min(info.file_size, self.budget)
        check_memory(2 * limit, f"reading {name} of {self.path.name} ({info.file_size} bytes inflated)")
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
        except (zipfile.BadZipFile, zlib.error, EOFError, OSError, NotImplementedError, RuntimeError) as exc:
            raise _fail(self.path, f"{name} cannot be inflated ({exc}); the file is damaged") from None
        self.budget -= total
        return b"".join(chunks)


def _valid_mask(path: Path, rd: _Reader, record3: Optional[ET.Element], count: int,
                shape: tuple[int, int]) -> tuple[Optional[np.ndarray], Optional[str]]:
    """The valid-points bitmask (LSB first, 1 = valid) and where its link was found."""
    link = _text(record3, "DataLink", "ValidPointsLink")
    where = "Record3/DataLink" if link else None
    if link is None:  # Urushi's earlier writer put it here
        link = _text(record3, "ValidPointsLink")
        where = "Record3" if link else None
    if link is None:
        return None, None
    blob = rd.member(link, "valid points")
    md5 = _text(record3, "DataLink", "MD5ChecksumValidPoints")
    if md5 and hashlib.md5(blob).hexdigest().lower() != md5.lower():
        raise _fail(path, f"{link} does not match its MD5 checksum; the file is damaged")
    if len(blob) * 8 < count:
        raise _fail(path, f"{link} has {len(blob) * 8} bits for {count} points; the file is damaged")
    bits = np.unpackbits(np.frombuffer(blob, np.uint8), count=count, bitorder="little")
    return bits.astype(bool).reshape(shape), where


def _point_data(path: Path, rd: _Reader, record3: Optional[ET.Element], count: int,
                dtype: np.dtype) -> np.ndarray:
    """Raw Z values (float64, NaN for empty XML data) from the binary link or the DataList."""
    link = _text(record3, "DataLink", "PointDataLink")
    if link is not None:
        blob = rd.member(link, "point data")
        if len(blob) != count * dtype.itemsize:
            raise _fail(path, f"{link} holds {len(blob)} bytes, the matrix needs {count * dtype.itemsize}; "
                              "the file is damaged")
        md5 = _text(record3, "DataLink", "MD5ChecksumPointData")
        if md5 and hashlib.md5(blob).hexdigest().lower() != md5.lower():
            raise _fail(path, f"{link} does not match its MD5 checksum; the file is damaged")
        return np.frombuffer(blob, dtype=dtype).astype(np.float64)
    data = _find(record3, "DataList")
    if data is None:
        raise _fail(path, "Record3 has neither a PointDataLink nor a DataList; the file holds no heights")
    values = [(d.text or "").strip() for d in data if _local(d.tag) == "Datum"]
    if len(values) != count:
        raise _fail(path, f"DataList holds {len(values)} values, the matrix needs {count}")
    return np.array([_number(path, v, f"DataList value {i}") if v else np.nan for i, v in enumerate(values)])


def read(path: str | os.PathLike, max_bytes: int = MAX_BYTES, max_ratio: float = MAX_RATIO) -> HeightMap:
    """Read an x3p surface (feature type SUR) into a :class:`HeightMap` (metres).

    Raises
    ------
    UrushiInputError
        Not a ZIP, hostile or damaged content (see module docstring), a profile or point
        cloud instead of a surface, absolute X/Y axes, an unknown data type, non-numeric
        sizes or increments, wrong data length or checksum, more memory than the limit.
    """
    path = Path(path)
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, ValueError, EOFError, NotImplementedError):
        raise _fail(path, "not a ZIP archive, so not an x3p file; check the file") from None
    except OSError as exc:
        raise _fail(path, f"cannot read the ZIP archive ({exc.strerror or exc}); check the file") from None
    with zf:
        rd = _Reader(path, zf, max_bytes, max_ratio)
        try:
            root = parse_xml(rd.member("main.xml", "main.xml"))
        except ValueError as exc:
            raise _fail(path, str(exc)) from None
        feature = _text(root, "Record1", "FeatureType")
        if feature != "SUR":
            raise _fail(path, f"feature type {feature!r} is not a surface (SUR); only areal height maps are supported")
        axes = _find(root, "Record1", "Axes")
        incr, offs = [], []
        for axis in ("CX", "CY"):
            kind = _text(axes, axis, "AxisType")
            if kind != "I":
                raise _fail(path, f"axis {axis} has AxisType {kind!r}; only incremental (I) X/Y axes are supported")
            incr.append(_number(path, _text(axes, axis, "Increment"), f"{axis} <Increment>"))
            offs.append(_number(path, _text(axes, axis, "Offset", default="0"), f"{axis} <Offset>"))
        z_type = _text(axes, "CZ", "DataType")
        if z_type not in _DTYPES:
            raise _fail(path, f"Z data type {z_type!r} is not one of I, L, F, D")
        z_inc = _number(path, _text(axes, "CZ", "Increment", default="1"), "CZ <Increment>")
        z_off = _number(path, _text(axes, "CZ", "Offset", default="0"), "CZ <Offset>")
        record3 = _find(root, "Record3")
        size = [int(_number(path, _text(record3, "MatrixDimension", f"Size{a}"), f"<Size{a}>", int))
                for a in "XYZ"]
        if size[2] != 1 or size[0] < 1 or size[1] < 1:
            raise _fail(path, f"matrix {size[0]} x {size[1]} x {size[2]}: need SizeX, SizeY >= 1 and SizeZ = 1 (one height layer)")
        count = size[0] * size[1]
        dtype = np.dtype(_DTYPES[z_type])
        if count * dtype.itemsize > max_bytes:
            raise _fail(path, f"matrix of {count} points exceeds the {max_bytes}-byte budget; refusing it")
        check_memory(_READ_BYTES_PER_POINT * count, f"reading the {size[0]} x {size[1]} matrix of {path.name}")
        raw = _point_data(path, rd, record3, count, dtype)
        mask, mask_at = _valid_mask(path, rd, record3, count, (size[1], size[0]))
        z = z_off + z_inc * raw.reshape(size[1], size[0])
        source = {"file": str(path), "format": "x3p", "height_unit": "m", "z_data_type": z_type,
                  "z_increment_m": z_inc, "z_offset_m": z_off, "origin_m": offs,
                  "instrument": _text(root, "Record2", "Instrument", "Model"),
                  "valid_points_link": mask is not None, "valid_points_link_in": mask_at,
                  "main_xml_folder": rd.prefix or None}
        if not all(v > 0 for v in incr):
            raise _fail(path, f"X/Y increments {incr} must be positive lengths in metres")
        return make_heightmap(z, incr, mask, source, path.name)


def write(path: str | os.PathLike, z: np.ndarray, pitch: tuple[float, float], mask: Optional[np.ndarray] = None,
          data_type: str = "D", z_increment: float = 1.0, z_offset: float = 0.0) -> Path:
    """Write heights ``z`` (metres, rows = y) as an x3p surface, atomically.

    ``data_type`` I/L store ``round((z − z_offset) / z_increment)`` as int16/int32; F/D
    store floats (then increment 1 and offset 0 are the norm). Invalid points (``mask``
    False or NaN) get a valid-points bitmask, linked from ``Record3/DataLink`` as the standard
    says (and NaN for float types).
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
        # ISO 25178-72: the link and its checksum belong inside DataLink (surfalize, Gwyddion read it there).
        valid_xml = (f"<ValidPointsLink>bindata/valid.bin</ValidPointsLink>"
                     f"<MD5ChecksumValidPoints>{hashlib.md5(valid_blob).hexdigest()}</MD5ChecksumValidPoints>")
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
           f"{hashlib.md5(blob).hexdigest()}</MD5ChecksumPointData>{valid_xml}</DataLink></Record3>"
           "<Record4><ChecksumFile>md5checksum.hex</ChecksumFile></Record4></p:ISO5436_2>\n").encode()
    with atomic_path(path) as tmp:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("main.xml", xml)
            zf.writestr("bindata/data.bin", blob)
            if valid_blob is not None:
                zf.writestr("bindata/valid.bin", valid_blob)
            zf.writestr("md5checksum.hex", f"{hashlib.md5(xml).hexdigest()} *main.xml\n")
    return Path(path)
