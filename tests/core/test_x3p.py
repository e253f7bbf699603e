"""x3p defects found on real files (issue 14) and hostile or damaged archives (issue 15).

The valid-points mask sits in ``Record3/DataLink`` (ISO 25178-72, the OpenGPS samples);
``main.xml`` may sit in one folder (x3ptools); XML is parsed with DOCTYPE/entities refused
in any encoding; ZIP damage and memory are checked before anything is allocated.
"""

from __future__ import annotations

import hashlib
import re
import struct
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest

from urushi.core import heightmap
from urushi.core.heightmap import x3p
from urushi.core.util.errors import UrushiInputError

REAL = Path(__file__).resolve().parents[1] / "data" / "realdata" / "heightmaps"
SAMPLE4 = REAL / "openfmc_ISO5436-sample4.x3p"


def _members(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as zf:
        return {i.filename: zf.read(i) for i in zf.infolist() if not i.is_dir()}


def _zip(path: Path, members: dict[str, bytes], compress: int = zipfile.ZIP_DEFLATED) -> Path:
    with zipfile.ZipFile(path, "w", compression=compress) as zf:
        for name, blob in members.items():
            zf.writestr(name, blob)
    return path


def _binary_twin(tmp_path: Path, garbage: int = 32767, where: str = "DataLink") -> Path:
    """sample4 (XML data, one empty Datum) re-coded as int16 binary with a valid-points mask.

    The masked point holds ``garbage``: a reader that ignores the mask uses it as a height.
    """
    xml = _members(SAMPLE4)["main.xml"].decode("utf-8")
    data = re.search(r"<DataList>.*</DataList>", xml, re.S)
    values = re.findall(r"<Datum>([^<]*)</Datum>|<Datum/>", data.group(0))
    raw = np.array([int(v) if v else garbage for v in values], dtype="<i2")
    valid = bytes([0b01111111, 0b11111111])  # LSB first: point 7 (x=3, y=1) is the empty Datum
    assert values[7] == "" and raw.size == 16
    blob = raw.tobytes()
    mask_xml = (f"<ValidPointsLink>bindata/valid.bin</ValidPointsLink>"
                f"<MD5ChecksumValidPoints>{hashlib.md5(valid).hexdigest()}</MD5ChecksumValidPoints>")
    link = (f"<DataLink><PointDataLink>bindata/data.bin</PointDataLink>"
            f"<MD5ChecksumPointData>{hashlib.md5(blob).hexdigest()}</MD5ChecksumPointData>"
            + (mask_xml if where == "DataLink" else "") + "</DataLink>"
            + (mask_xml.split("<MD5")[0] if where == "Record3" else ""))
    xml = xml[:data.start()] + link + xml[data.end():]
    return _zip(tmp_path / "sample4_bin.x3p", {"main.xml": xml.encode("utf-8"), "bindata/data.bin": blob,
                                               "bindata/valid.bin": valid})


@pytest.mark.parametrize("where", ["DataLink", "Record3"])
def test_sample4_and_its_int16_binary_twin_agree_on_mask_and_R(tmp_path: Path, where: str) -> None:
    xml_map = heightmap.load(SAMPLE4)
    twin = heightmap.load(_binary_twin(tmp_path, where=where))  # Record3: Urushi 0.1.0's own layout
    assert xml_map.shape == twin.shape == (4, 4)
    assert xml_map.n_valid == twin.n_valid == 15 and not twin.mask[1, 3]
    assert twin.source["valid_points_link_in"] == ("Record3/DataLink" if where == "DataLink" else "Record3")
    np.testing.assert_array_equal(xml_map.z, twin.z)  # NaN at the masked point in both
    r_xml = heightmap.roughness(xml_map, normals="gradient", keep_arrays=False)
    r_bin = heightmap.roughness(twin, normals="gradient", keep_arrays=False)
    assert r_xml.n_invalid_heights == r_bin.n_invalid_heights == 1
    assert r_bin.R == r_xml.R


def test_hand_made_valid_points_bit_order_is_lsb_first(tmp_path: Path) -> None:
    z = np.arange(12, dtype=np.float64).reshape(3, 4) * 1e-7
    src = _members(x3p.write(tmp_path / "g.x3p", z, (1e-6, 1e-6), mask=np.ones((3, 4), bool) & (z < 1)))
    pattern = bytes([0b10100101, 0b00001100])  # bits LSB first: 1 0 1 0 0 1 0 1 | 0 0 1 1
    xml = src["main.xml"].decode()
    xml = xml.replace("</DataLink>", "<ValidPointsLink>bindata/valid.bin</ValidPointsLink>"
                                     f"<MD5ChecksumValidPoints>{hashlib.md5(pattern).hexdigest()}"
                                     "</MD5ChecksumValidPoints></DataLink>")
    hm = heightmap.load(_zip(tmp_path / "p.x3p", {"main.xml": xml.encode(), "bindata/data.bin": src["bindata/data.bin"],
                                                  "bindata/valid.bin": pattern}))
    assert np.flatnonzero(hm.mask).tolist() == [0, 2, 5, 7, 10, 11]
    bad = _zip(tmp_path / "md5.x3p", {"main.xml": xml.encode(), "bindata/data.bin": src["bindata/data.bin"],
                                      "bindata/valid.bin": bytes([0xFF, 0x0F])})
    with pytest.raises(UrushiInputError, match="valid.bin does not match its MD5"):
        heightmap.load(bad)


def test_writer_puts_the_mask_link_where_the_standard_says(tmp_path: Path) -> None:
    z = np.linspace(0, 1e-6, 20).reshape(4, 5)
    mask = np.ones(z.shape, bool)
    mask[2, 3] = False
    xml = _members(x3p.write(tmp_path / "w.x3p", z, (1e-6, 1e-6), mask, "I", 1e-9))["main.xml"].decode()
    link = re.search(r"<DataLink>(.*)</DataLink>", xml).group(1)
    assert "<ValidPointsLink>bindata/valid.bin</ValidPointsLink>" in link and "<MD5ChecksumValidPoints>" in link
    assert xml.count("ValidPointsLink>") == 2  # once opened, once closed: nowhere else
    assert heightmap.load(tmp_path / "w.x3p").mask.tolist() == mask.tolist()


def test_main_xml_in_one_folder_with_macos_metadata_is_read(tmp_path: Path) -> None:
    src = _members(x3p.write(tmp_path / "s.x3p", np.ones((3, 4)) * 1e-6, (2e-6, 2e-6)))
    members = {f"land/{n}": b for n, b in src.items()}
    members.update({"__MACOSX/._land": b"\0" * 20, "land/bindata/.DS_Store": b"\0" * 30,
                    "__MACOSX/land/bindata/._.DS_Store": b"x"})
    hm = heightmap.load(_zip(tmp_path / "folder.x3p", members))
    assert hm.shape == (3, 4) and hm.source["main_xml_folder"] == "land/"
    real = heightmap.load(REAL / "x3ptools_sample-land.x3p")  # x3ptools: sample-land/main.xml + __MACOSX/
    assert real.shape == (256, 918) and real.source["main_xml_folder"] == "sample-land/"


@pytest.mark.parametrize("extra, message", [
    ({"main.xml": None}, "holds 2 main.xml"),
    ({"other/main.xml": None}, "holds 2 main.xml"),
    ({"stray.bin": b"x"}, "one folder that holds every member"),
    ({"land/../../evil": b"x"}, "path traversal"),
])
def test_ambiguous_or_escaping_folders_are_refused(tmp_path: Path, extra: dict, message: str) -> None:
    src = _members(x3p.write(tmp_path / "s.x3p", np.ones((3, 4)), (2e-6, 2e-6)))
    members = {f"land/{n}": b for n, b in src.items()}
    members.update({k: (src["main.xml"] if v is None else v) for k, v in extra.items()})
    with pytest.raises(UrushiInputError, match=message):
        heightmap.load(_zip(tmp_path / "bad.x3p", members))


def _with_xml(tmp_path: Path, xml: bytes) -> Path:
    src = _members(x3p.write(tmp_path / "s.x3p", np.ones((4, 5)) * 1e-6, (1e-6, 1e-6)))
    src["main.xml"] = xml
    return _zip(tmp_path / "x.x3p", src)


def _good_xml(tmp_path: Path) -> str:
    return _members(x3p.write(tmp_path / "s.x3p", np.ones((4, 5)) * 1e-6, (1e-6, 1e-6)))["main.xml"].decode()


def test_utf16_main_xml_reads_but_its_entities_are_refused(tmp_path: Path) -> None:
    body = _good_xml(tmp_path).split("?>", 1)[1]
    plain = ('<?xml version="1.0" encoding="UTF-16"?>' + body).encode("utf-16")
    assert heightmap.load(_with_xml(tmp_path, plain)).shape == (4, 5)
    evil = ('<?xml version="1.0" encoding="UTF-16"?><!DOCTYPE p [<!ENTITY e "ab">]>'
            + body.replace("synthetic", "&e;")).encode("utf-16")
    for variant in (evil, evil[2:]):  # with and without the byte-order mark
        with pytest.raises(UrushiInputError, match="DOCTYPE or entities"):
            heightmap.load(_with_xml(tmp_path, variant))


def test_doctype_after_a_long_comment_is_refused(tmp_path: Path) -> None:
    head, body = _good_xml(tmp_path).split("?>", 1)
    xml = head + "?><!--" + "x" * 70_000 + '--><!DOCTYPE p [<!ENTITY e "ab">]>' + body.replace("synthetic", "&e;")
    with pytest.raises(UrushiInputError, match="DOCTYPE or entities"):
        heightmap.load(_with_xml(tmp_path, xml.encode()))
    undeclared = head + "?>" + body.replace("synthetic", "&e;")
    with pytest.raises(UrushiInputError, match="not valid XML"):
        heightmap.load(_with_xml(tmp_path, undeclared.encode()))


def _patch_headers(path: Path, member: str, offset_local: int, offset_central: int, value: bytes) -> Path:
    """Overwrite a field of ``member``'s local and central ZIP headers (flag bits, method)."""
    data = bytearray(path.read_bytes())
    name = member.encode()
    for sig, start, off in ((b"PK\x03\x04", 30, offset_local), (b"PK\x01\x02", 46, offset_central)):
        for m in re.finditer(re.escape(sig), bytes(data)):
            if data[m.start() + start:m.start() + start + len(name)] == name:
                data[m.start() + off:m.start() + off + len(value)] = value
    path.write_bytes(bytes(data))
    return path


@pytest.mark.parametrize("damage, message", [
    (lambda p: _patch_headers(p, "bindata/data.bin", 6, 8, struct.pack("<H", 1)), "encrypted"),
    (lambda p: _patch_headers(p, "bindata/data.bin", 8, 10, struct.pack("<H", 9)), "compression method 9"),
])
def test_encrypted_or_deflate64_member_is_refused(tmp_path: Path, damage, message: str) -> None:
    good = x3p.write(tmp_path / "g.x3p", np.random.default_rng(1).normal(size=(40, 40)) * 1e-7, (1e-6, 1e-6))
    with pytest.raises(UrushiInputError, match=message):
        heightmap.load(damage(good))


def test_deleted_chunk_is_one_input_error(tmp_path: Path) -> None:
    good = x3p.write(tmp_path / "g.x3p", np.random.default_rng(2).normal(size=(60, 60)) * 1e-7, (1e-6, 1e-6))
    data = good.read_bytes()
    start = data.index(b"bindata/data.bin") + 200  # inside the deflated height data
    for cut in (data[:start] + data[start + 512:], data[:start] + bytes(512) + data[start + 512:]):
        (tmp_path / "cut.x3p").write_bytes(cut)
        with pytest.raises(UrushiInputError, match=r"cut\.x3p: .*(damaged|not a ZIP)"):
            heightmap.load(tmp_path / "cut.x3p")


@pytest.mark.parametrize("old, new, message", [
    ("<Increment>1e-06</Increment>", "<Increment>one</Increment>", r"CX <Increment> is 'one', not a number"),
    ("<Increment>1e-06</Increment>", "<Increment>inf</Increment>", r"not a finite number"),
    ("<SizeX>5</SizeX>", "<SizeX>5.5</SizeX>", r"<SizeX> is '5.5', not a number"),
    ("<SizeX>5</SizeX>", "<SizeX></SizeX>", r"<SizeX> is missing; the file is damaged"),
])
def test_non_numeric_axis_fields_are_refused(tmp_path: Path, old: str, new: str, message: str) -> None:
    xml = _good_xml(tmp_path)
    assert old in xml
    with pytest.raises(UrushiInputError, match=message):
        heightmap.load(_with_xml(tmp_path, xml.replace(old, new, 1).encode()))


def test_inflated_size_is_checked_against_the_memory_limit_before_allocating(tmp_path: Path, monkeypatch) -> None:
    z = np.random.default_rng(3).normal(size=(600, 600)) * 1e-7
    big = x3p.write(tmp_path / "big.x3p", z, (1e-6, 1e-6))  # 2.9 MB of heights
    monkeypatch.setenv("URUSHI_MAX_MEMORY_GIB", "0.002")  # 2 MiB
    tracemalloc.start()
    try:
        with pytest.raises(UrushiInputError, match="big.x3p.*needs about .* GiB of memory"):
            heightmap.load(big)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1 << 20  # refused before the 2.9 MB member was inflated
    monkeypatch.setenv("URUSHI_MAX_MEMORY_GIB", "1")
    assert heightmap.load(big).shape == (600, 600)
