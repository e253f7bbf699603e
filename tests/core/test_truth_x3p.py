"""An x3p file assembled by hand to ISO 25178-72 / ISO 5436-2, not by Urushi's writer (issue 23).

The reader used to be checked only against its own writer, so the same mistake in both (the
valid-points bit order, or the element that links the mask) went unnoticed. Here main.xml,
the int16 point data and the valid-points bytes are written literally: the mask is a
hand-made bit pattern, least significant bit first, 1 = valid, point index k = x + SizeX · y
(X fastest), linked from ``Record3/DataLink/ValidPointsLink`` as the standard says.
"""

from __future__ import annotations

import hashlib
import zipfile

import numpy as np
import pytest

from urushi.core.heightmap import x3p

NX, NY = 5, 4
Z_INC, Z_OFF = 1e-8, 2e-7  # I-coded heights: z = offset + increment · raw
#: Valid-points bytes, LSB first: points 4 (x 4, y 0), 10 (x 0, y 2) and 17 (x 2, y 3) invalid.
#: 0xEF = 1110 1111 (bit 4 clear), 0xFB = 1111 1011 (bit 2 → point 10), 0x0D = 0000 1101
#: (points 16, 18, 19 valid, 17 invalid, bits 4–7 are padding).
MASK_BYTES = bytes([0xEF, 0xFB, 0x0D])
INVALID_ROW_COL = [(0, 4), (2, 0), (3, 2)]
#: Masked points hold a value no height has, so using them as heights shows.
JUNK = 32767

# Schema: ISO 5436-2 (x3p) main.xml; only what a reader of an areal surface needs.
MAIN_XML = """<?xml version="1.0" encoding="UTF-8"?>
<p:ISO5436_2 xmlns:p="http://www.opengps.eu/2008/ISO5436_2">
  <Record1>
    <Revision>ISO5436 - 2000</Revision>
    <FeatureType>SUR</FeatureType>
    <Axes>
      <CX><AxisType>I</AxisType><DataType>D</DataType><Increment>2e-06</Increment><Offset>0</Offset></CX>
      <CY><AxisType>I</AxisType><DataType>D</DataType><Increment>3e-06</Increment><Offset>0</Offset></CY>
      <CZ><AxisType>A</AxisType><DataType>I</DataType><Increment>{inc}</Increment><Offset>{off}</Offset></CZ>
    </Axes>
  </Record1>
  <Record2>
    <Date>2026-12-15T12:00:00+00:00</Date>
    <Instrument><Manufacturer>hand</Manufacturer><Model>fixture</Model><Serial>0</Serial><Version>1</Version></Instrument>
    <CalibrationDate>2026-12-15T12:00:00+00:00</CalibrationDate>
    <ProbingSystem><Type>NonContacting</Type><Identification>none</Identification></ProbingSystem>
    <Comment>valid-points fixture for tests/core/test_truth_x3p.py</Comment>
  </Record2>
  <Record3>
    <MatrixDimension><SizeX>{nx}</SizeX><SizeY>{ny}</SizeY><SizeZ>1</SizeZ></MatrixDimension>
    <DataLink>
      <PointDataLink>bindata/data.bin</PointDataLink>
      <MD5ChecksumPointData>{md5_data}</MD5ChecksumPointData>
      <ValidPointsLink>bindata/valid.bin</ValidPointsLink>
      <MD5ChecksumValidPoints>{md5_valid}</MD5ChecksumValidPoints>
    </DataLink>
  </Record3>
  <Record4><ChecksumFile>md5checksum.hex</ChecksumFile></Record4>
</p:ISO5436_2>
"""


def raw_heights() -> np.ndarray:
    """int16 raw values, rows = y, X fastest; masked points hold JUNK."""
    raw = (np.arange(NX * NY, dtype=np.int16).reshape(NY, NX) * 7 - 40)
    for r, c in INVALID_ROW_COL:
        raw[r, c] = JUNK
    return raw


def write_fixture(path) -> None:
    data = raw_heights().astype("<i2").tobytes()  # little-endian int16, the x3p byte order
    xml = MAIN_XML.format(inc=Z_INC, off=Z_OFF, nx=NX, ny=NY, md5_data=hashlib.md5(data).hexdigest(),
                          md5_valid=hashlib.md5(MASK_BYTES).hexdigest()).encode()
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("main.xml", xml)
        zf.writestr("bindata/data.bin", data)
        zf.writestr("bindata/valid.bin", MASK_BYTES)
        zf.writestr("md5checksum.hex", f"{hashlib.md5(xml).hexdigest()} *main.xml\n")


def expected_mask() -> np.ndarray:
    mask = np.ones((NY, NX), dtype=bool)
    for r, c in INVALID_ROW_COL:
        mask[r, c] = False
    return mask


def test_hand_made_iso_mask_is_read_bit_for_bit(tmp_path):
    path = tmp_path / "fixture.x3p"
    write_fixture(path)
    hm = x3p.read(path)
    assert hm.shape == (NY, NX) and hm.pitch == pytest.approx((2e-6, 3e-6))
    assert np.array_equal(hm.mask, expected_mask())
    assert int(hm.mask.sum()) == NX * NY - 3
    want = Z_OFF + Z_INC * raw_heights().astype(np.float64)
    assert np.allclose(hm.z[hm.mask], want[expected_mask()], rtol=0, atol=1e-15)
    assert np.all(np.isnan(hm.z[~hm.mask]))  # the junk values never become heights


def test_writer_puts_the_mask_where_the_standard_says_lsb_first(tmp_path):
    path = tmp_path / "written.x3p"
    z = Z_OFF + Z_INC * raw_heights().astype(np.float64)
    x3p.write(path, z, (2e-6, 3e-6), mask=expected_mask())
    with zipfile.ZipFile(path) as zf:
        xml = zf.read("main.xml").decode()
        link = xml.split("<DataLink>", 1)[1].split("</DataLink>", 1)[0]
        assert "<ValidPointsLink>" in link, xml
        name = link.split("<ValidPointsLink>", 1)[1].split("</ValidPointsLink>", 1)[0].strip()
        assert zf.read(name)[:3] == MASK_BYTES  # the same bytes as the hand-made pattern
