"""Zygo MetroPro ``.dat`` (binary, big-endian); Zygo Mx ``.datx`` (HDF5) is read by :mod:`.datx`.

MetroPro layout (MetroPro Reference Guide 0347M, as read by Gwyddion's metropro.c and
SurfaceTopography): magic ``88 1b 03 6f/70/71`` (header formats 1, 2, 3; header 834, 834 or
4096 bytes), the intensity block (``ac_n_bytes``), then ``cn_height × cn_width`` big-endian
int32 phase counts, ≥ 2147483640 meaning invalid. Heights in metres are
``counts · intf_scale_factor · wavelength_in · obliquity_factor / R`` with R = 4096, 32768,
131072 for ``phase_res`` = 0, 1, 2, negated when ``sign`` ≠ 0; the pitch is ``lateral_res`` (m).

surfalize 0.19.2 maps ``phase_res`` 1, 2, 3 to 4096, 32768, 131072 instead, so for the usual
``phase_res = 1`` its heights are 8× those of the Reference Guide (tests/realdata/
test_vendor_formats.py documents the factor on a real file). Urushi follows the Guide.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..model import HeightMap, make_heightmap
from .binary import Blob, dimensions

_HEADERS = {(b"\x88\x1b\x03\x6f", 1): 834, (b"\x88\x1b\x03\x70", 2): 834, (b"\x88\x1b\x03\x71", 3): 4096}
_RESOLUTION = {0: 4096, 1: 32768, 2: 131072}
_INVALID = 2147483640


def read_dat(path: Path) -> HeightMap:
    """Zygo MetroPro ``.dat``: phase counts scaled to metres, pitch ``lateral_res`` (module docstring)."""
    blob = Blob.read(path)
    version, size = blob.unpack(">HI", 4, "the MetroPro header")
    if _HEADERS.get((blob.data[:4], version)) != size:
        raise blob.fail("not a Zygo MetroPro file (magic, header format and header size do not match); a text "
                        "grid named .dat is read with --format grid")
    ac_w, ac_h, buckets = blob.unpack(">3H", 52, "the MetroPro header")
    (ac_bytes,) = blob.unpack(">I", 60, "the MetroPro header")
    cn_w, cn_h = blob.unpack(">2H", 68, "the MetroPro header")
    if ac_bytes != 2 * ac_w * ac_h * buckets:
        raise blob.fail(f"intensity block declares {ac_bytes} bytes for {ac_w} x {ac_h} x {buckets} values; "
                        "the file is corrupt")
    nx, ny = dimensions(blob, cn_w, cn_h, "the MetroPro phase block", 4)
    scale, wavelength = blob.unpack(">2f", 164, "the MetroPro header")
    (obliquity,) = blob.unpack(">f", 176, "the MetroPro header")
    (lateral,) = blob.unpack(">f", 184, "the MetroPro header")
    (phase_res,) = blob.unpack(">h", 218, "the MetroPro header")
    (sign,) = blob.unpack(">h", 232, "the MetroPro header")
    if phase_res not in _RESOLUTION or not (wavelength > 0 and lateral > 0):
        raise blob.fail(f"phase resolution {phase_res}, wavelength {wavelength} m and lateral resolution "
                        f"{lateral} m give no usable scale; export the map with its calibration")
    counts = blob.array(size + ac_bytes, ">i4", nx * ny).reshape(ny, nx)
    z = counts.astype(np.float64)
    z[counts >= _INVALID] = np.nan
    z *= (-1.0 if sign else 1.0) * scale * wavelength * obliquity / _RESOLUTION[phase_res]
    source = {"file": str(path), "format": "dat", "height_unit": "m", "units_from": "file",
              "phase_res": int(phase_res),
              "heights_as": "MetroPro Reference Guide (surfalize reads 8x for phase_res 1)"}
    return make_heightmap(z, (lateral, lateral), None, source, path.name)

