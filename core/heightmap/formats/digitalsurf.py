"""Digital Surf ``.sur`` (classic and compressed) and ISO 25178-71 ``.sdf`` (ASCII and binary).

Heights and steps are computed in micrometres with surfalize 0.19.2's arithmetic and
order of operations (bit-identical readings, tested on real files), then turned into metres
by :func:`.vendor.surface_um`. Header sizes are checked against the file length, compressed
streams are inflated with a bound of the declared size (no zip bombs), and the grid against
the memory limit, all before any array is allocated.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

from ..model import HeightMap
from .binary import Blob, dimensions, um_per
from .vendor import surface_um

#: The 512-byte SUR object header (little-endian, no padding); the names are the fields used.
_SUR_HEADER = struct.Struct("<12shhhh30s30shhhhhf4xhiiiiifff16s16s16s16s16s16s16s16s16sfffhhh12xhhhhhhhfI6xhh"
                            "128sfffff13s13s")
_SUR_FIELDS = {"code": 0, "n_objects": 2, "version": 3, "type": 4, "name_object": 5, "name_operator": 6,
               "non_measured": 10, "bits": 13, "min_point": 14, "nx": 16, "ny": 17, "n_total": 18,
               "spacing_x": 19, "spacing_y": 20, "spacing_z": 21, "unit_x": 25, "unit_y": 26, "unit_z": 27,
               "compressed_size": 45, "len_comment": 46, "len_private": 47, "offset_z": 51}
_SUR_SURFACE, _SUR_PROFILE, _SUR_RGB_INTENSITY_SURFACE = 2, 1, 16
_SUR_DTYPES = {16: "<i2", 32: "<i4"}


def _sur_header(blob: Blob) -> dict:
    values = blob.unpack(_SUR_HEADER.format, 0, "the 512-byte SUR header")
    h = {k: values[i] for k, i in _SUR_FIELDS.items()}
    for k, v in h.items():
        if isinstance(v, bytes):
            h[k] = _decode(v)
    if h["code"] not in ("DIGITAL SURF", "DSCOMPRESSED") or h["version"] != 1:
        raise blob.fail("not a Digital Surf file (no 'DIGITAL SURF'/'DSCOMPRESSED' header of version 1)")
    if h["n_objects"] > 1:
        raise blob.fail(f"holds {h['n_objects']} objects (a series or multilayer studiable); export one surface")
    gwyddion = h["type"] == _SUR_PROFILE and h["name_object"] == "SCRATCH" and h["name_operator"] == "csm"
    if h["type"] not in (_SUR_SURFACE, _SUR_RGB_INTENSITY_SURFACE) and not gwyddion:
        raise blob.fail(f"studiable type {h['type']} is not a surface (2); export the surface, not a profile or image")
    if h["bits"] not in _SUR_DTYPES or h["len_comment"] < 0 or h["len_private"] < 0:
        raise blob.fail(f"header declares {h['bits']} bits per point, comment {h['len_comment']} and private "
                        f"zone {h['len_private']} bytes; the file is corrupt")
    return h


def _decode(raw: bytes) -> str:
    try:
        return raw.decode("utf-8").rstrip(" \x00")
    except UnicodeDecodeError:  # older writers store 'µm' in Latin-1
        return raw.decode("latin-1").rstrip(" \x00")


def _sur_compressed(blob: Blob, h: dict, offset: int, n_bytes: int) -> bytes:
    """Inflate the streams of a compressed SUR data block, never beyond ``n_bytes`` in total."""
    (n_dirs,) = blob.unpack("<I", offset, "the compressed data directory")
    blob.need(offset + 4, 8 * n_dirs, f"the compressed data directory of {n_dirs} streams")
    dirs = [blob.unpack("<2I", offset + 4 + 8 * i) for i in range(n_dirs)]
    if 4 + sum(8 + z for _, z in dirs) != h["compressed_size"] or sum(r for r, _ in dirs) != n_bytes:
        raise blob.fail(f"compressed streams declare {sum(r for r, _ in dirs)} bytes, the grid needs {n_bytes}; "
                        "the file is corrupt")
    out, at = [], offset + 4 + 8 * n_dirs
    for raw_len, zip_len in dirs:
        blob.need(at, zip_len, "a compressed data stream")
        inflater = zlib.decompressobj()
        try:
            chunk = inflater.decompress(blob.data[at:at + zip_len], raw_len + 1)
        except zlib.error as exc:
            raise blob.fail(f"a compressed data stream is corrupt ({exc})") from None
        if len(chunk) != raw_len:
            raise blob.fail(f"a compressed stream inflates to {len(chunk)} bytes, its directory says {raw_len}")
        out.append(chunk)
        at += zip_len
    return b"".join(out)


def read_sur(path: Path) -> HeightMap:
    """Digital Surf ``.sur``: integer heights × ``spacing_z`` in the file's z unit, steps in its x/y units.

    Heights are ``raw · spacing_z · f_z + offset_z`` µm (surfalize adds ``offset_z`` after the
    unit conversion); with non-measured points flagged, raw ``min_point − 2`` is invalid.
    """
    blob = Blob.read(path)
    h = _sur_header(blob)
    packed = h["code"] == "DIGITAL SURF"  # compressed data may be smaller than the grid
    nx, ny = dimensions(blob, h["nx"], h["ny"], "the SUR header", h["bits"] // 8 if packed else 0)
    if h["n_total"] != nx * ny:
        raise blob.fail(f"header declares {h['n_total']} points for a {nx} x {ny} grid; the file is corrupt")
    dtype, offset = _SUR_DTYPES[h["bits"]], _SUR_HEADER.size + h["len_comment"] + h["len_private"]
    if packed:
        data = blob.array(offset, dtype, nx * ny)
    else:
        raw = _sur_compressed(blob, h, offset, nx * ny * np.dtype(dtype).itemsize)
        data = np.frombuffer(raw, dtype=dtype)
    data = data.reshape(ny, nx)
    invalid = data == h["min_point"] - 2 if h["non_measured"] == 1 else None
    z = data * h["spacing_z"]
    z = z * um_per(blob, h["unit_z"], "height")
    step_x = um_per(blob, h["unit_x"], "x step") * h["spacing_x"]
    step_y = um_per(blob, h["unit_y"], "y step") * h["spacing_y"]
    if invalid is not None:
        z[invalid] = np.nan
    z += h["offset_z"]
    return surface_um(blob, z, step_x, step_y, "sur", {"sur_compressed": h["code"] == "DSCOMPRESSED"})


_SDF_ASCII = (b"aISO-1.0", b"aISO-2.0")
_SDF_BINARY = {b"bISO-1.0": "<10s12s12sHHddddBBB", b"bISO-2.0": "<10s12s12sIIddddBBB"}
_SDF_DTYPES = {3: "<f4", 4: "<i1", 5: "<i2", 6: "<i4", 7: "<f8"}
_SDF_FIELDS = {"NumPoints": int, "NumProfiles": int, "Xscale": float, "Yscale": float, "Zscale": float,
               "Zresolution": float, "Compression": int, "DataType": int, "CheckType": int,
               "ManufacID": str, "CreateDate": str, "ModDate": str}
_M_TO_UM = 10 ** 6


def _sdf_ascii(blob: Blob) -> HeightMap:
    try:
        text = blob.data[8:].decode("ascii").lstrip()
    except UnicodeDecodeError as exc:
        raise blob.fail(f"ASCII SDF holds a non-ASCII byte at offset {8 + exc.start}; the file is corrupt") from None
    parts = text.split("*")
    if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3].strip()):
        raise blob.fail(f"ASCII SDF needs a header, data and trailer record separated by '*', found "
                        f"{len(parts) - 1} separators")
    header = {}
    for line in parts[0].strip().splitlines():
        name, sep, value = (s.strip() for s in line.partition("="))
        if not sep or name not in _SDF_FIELDS:
            raise blob.fail(f"ASCII SDF header line {line.strip()[:40]!r} is not a known 'Name = value' field")
        try:
            header[name] = _SDF_FIELDS[name](value)
        except ValueError:
            raise blob.fail(f"ASCII SDF header field {name} = {value[:40]!r} is not a number") from None
    missing = [k for k in ("NumPoints", "NumProfiles", "Xscale", "Yscale", "Zscale", "DataType") if k not in header]
    if missing or header["DataType"] not in _SDF_DTYPES:
        raise blob.fail(f"ASCII SDF header lacks {', '.join(missing) or 'a known DataType'}; it carries no scale")
    nx, ny = dimensions(blob, header["NumPoints"], header["NumProfiles"], "the SDF header")
    fields = parts[1].replace("BAD", "NAN").split()
    if len(fields) != nx * ny:
        raise blob.fail(f"ASCII SDF holds {len(fields)} values, its header declares {nx} x {ny}")
    try:
        data = np.array([float(f) for f in fields], dtype="d").reshape(ny, nx)
    except ValueError:
        raise blob.fail("ASCII SDF data record holds a value that is not a number or BAD") from None
    data *= _M_TO_UM * header["Zscale"]
    return surface_um(blob, data, header["Xscale"] * _M_TO_UM, header["Yscale"] * _M_TO_UM, "sdf",
                      {"sdf_encoding": "ascii"})


def _sdf_binary(blob: Blob, layout: str) -> HeightMap:
    values = blob.unpack(layout, 8, "the binary SDF header")
    n_points, n_profiles, xscale, yscale, zscale, _, _, data_type, _ = values[3:]
    if data_type not in _SDF_DTYPES:
        raise blob.fail(f"binary SDF data type {data_type} is not one of {sorted(_SDF_DTYPES)}")
    nx, ny = dimensions(blob, n_points, n_profiles, "the SDF header", np.dtype(_SDF_DTYPES[data_type]).itemsize)
    data = blob.array(8 + struct.calcsize(layout), _SDF_DTYPES[data_type], nx * ny)
    invalid = data == (np.finfo(data.dtype).min if data.dtype.kind == "f" else np.iinfo(data.dtype).min)
    z = data.astype("float64")
    z[invalid] = np.nan
    z = z * zscale * _M_TO_UM
    return surface_um(blob, z.reshape(ny, nx), xscale * _M_TO_UM, yscale * _M_TO_UM, "sdf",
                      {"sdf_encoding": "binary"})


def read_sdf(path: Path) -> HeightMap:
    """ISO 25178-71 surface data file ``.sdf`` (ISO-1.0/2.0, ASCII or binary); lengths in metres.

    ASCII ``BAD`` and the binary type minimum mark invalid points.
    """
    blob = Blob.read(path)
    magic = blob.data[:8]
    if magic in _SDF_ASCII:
        return _sdf_ascii(blob)
    if magic in _SDF_BINARY:
        return _sdf_binary(blob, _SDF_BINARY[magic])
    raise blob.fail("not an ISO 25178-71 SDF file (it does not start with aISO-1.0/2.0 or bISO-1.0/2.0)")
