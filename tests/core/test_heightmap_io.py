"""Height-map readers: every format, units, header rule, and hostile x3p files."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from urushi.core import heightmap
from urushi.core.util.errors import UrushiInputError
from urushi.core.heightmap import x3p
from urushi.core.synthetic import surfaces as S


@pytest.fixture(scope="module")
def surf():
    return S.with_laser(S.sinusoids((40, 50)), dropout_fraction=0.03, seed=2)


def _same(hm, surf, atol=1e-15):
    assert hm.shape == surf.z.shape
    assert np.array_equal(hm.mask, surf.mask)
    assert np.allclose(hm.z[hm.mask], surf.z[surf.mask], rtol=0, atol=atol)


@pytest.mark.parametrize("delim, ext", [(",", "csv"), ("\t", "txt"), (" ", "asc")])
def test_text_grid_roundtrip_with_header(tmp_path: Path, surf, delim: str, ext: str) -> None:
    p = tmp_path / f"h.{ext}"
    heightmap.readers.save_grid(p, surf.z, "um", delimiter=delim)
    text = "Keyence export\nrows: y\n" + p.read_text()
    p.write_text(text)
    hm = heightmap.load(p, height_unit="um", pitch=2, pitch_unit="um")
    _same(hm, surf, atol=1e-15)
    assert hm.pitch == (2e-6, 2e-6) and hm.source["header"][:2] == ["Keyence export", "rows: y"]


def test_semicolon_decimal_comma_and_markers(tmp_path: Path) -> None:
    p = tmp_path / "h.csv"
    p.write_text("x;y;z\n1,5;2,25;-;3\n1;2;3;4\n0;0;;1e-3\n")
    hm = heightmap.load(p, height_unit="mm", pitch=(1, 2), pitch_unit="um")
    assert hm.z[0, 0] == pytest.approx(1.5e-3) and hm.z[0, 1] == pytest.approx(2.25e-3)
    assert hm.n_valid == 10 and hm.pitch == (1e-6, 2e-6) and hm.source["delimiter"] == "semicolon"


@pytest.mark.parametrize("text, message", [
    ("", "no numeric line"),
    ("a,b\n", "no numeric line"),
    ("1,2,3\n1,2\n1,2,3\n", "line 2 has 2 fields"),
    ("1,2,3\n1,2,3\noops\n", "line 3 is not numbers"),
    ("1,2,3\n", "1 x 3 grid"),
])
def test_bad_text_files(tmp_path: Path, text: str, message: str) -> None:
    p = tmp_path / "h.csv"
    p.write_text(text)
    with pytest.raises(UrushiInputError, match=message):
        heightmap.load(p, height_unit="um", pitch=1e-6)


def test_units_are_required_and_checked(tmp_path: Path, surf) -> None:
    p = tmp_path / "h.npy"
    np.save(p, surf.z * 1e9)
    with pytest.raises(UrushiInputError, match="carries no units"):
        heightmap.load(p, pitch=2e-6)
    with pytest.raises(UrushiInputError, match="carries no pitch"):
        heightmap.load(p, height_unit="nm")
    with pytest.raises(UrushiInputError, match="unknown unit"):
        heightmap.load(p, height_unit="inch", pitch=2e-6)
    _same(heightmap.load(p, height_unit="nm", pitch=2e-6), surf, atol=1e-18)
    obj = tmp_path / "o.npy"
    np.save(obj, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(UrushiInputError, match="not a plain numeric"):
        heightmap.load(obj, height_unit="nm", pitch=2e-6)


def test_xyz_list_in_any_order_with_missing_nodes(tmp_path: Path, surf) -> None:
    x, y = S.coordinates(surf.z.shape, (2e-6, 3e-6))
    keep = surf.mask.ravel()
    rows = np.stack([x.ravel() * 1e3 + 5.0, y.ravel() * 1e3 - 1.0, surf.z.ravel() * 1e6], 1)[keep]
    rows = rows[np.random.default_rng(0).permutation(len(rows))]
    p = tmp_path / "h.xyz"
    p.write_text("x y z\n" + "\n".join(f"{a:.7f} {b:.7f} {c:.9g}" for a, b, c in rows))
    hm = heightmap.load(p, height_unit="um", xy_unit="mm")
    _same(hm, surf, atol=1e-14)
    assert hm.pitch == pytest.approx((2e-6, 3e-6), rel=1e-6)
    p.write_text("0 0 1\n1 0 1\n2.5 0 1\n0 1 1\n1 1 1\n2 1 1\n0 2 1\n1 2 1\n2 2 1\n")
    with pytest.raises(UrushiInputError, match="not on a regular grid"):
        heightmap.load(p, height_unit="um", xy_unit="mm")


@pytest.mark.parametrize("ext", ["exr", "tif"])
def test_float_images(tmp_path: Path, surf, ext: str) -> None:
    from urushi.core.util.oiio import openimageio

    oiio = openimageio()
    p = tmp_path / f"h.{ext}"
    data = np.where(surf.mask, surf.z * 1e6, 0).astype(np.float32)
    rgba = np.stack([data, data, data, surf.mask.astype(np.float32)], -1)
    out = oiio.ImageOutput.create(str(p))
    out.open(str(p), oiio.ImageSpec(data.shape[1], data.shape[0], 4, oiio.FLOAT))
    out.write_image(rgba)
    out.close()
    hm = heightmap.load(p, height_unit="um", pitch=2e-6)
    _same(hm, surf, atol=1e-12)
    out = oiio.ImageOutput.create(str(tmp_path / "i.tif"))
    out.open(str(tmp_path / "i.tif"), oiio.ImageSpec(8, 8, 1, oiio.UINT16))
    out.write_image(np.zeros((8, 8, 1), np.uint16))
    out.close()
    with pytest.raises(UrushiInputError, match="not floating point"):
        heightmap.load(tmp_path / "i.tif", height_unit="um", pitch=2e-6)


@pytest.mark.parametrize("dtype, inc, off, atol", [("D", 1.0, 0.0, 0.0), ("F", 1.0, 0.0, 1e-13),
                                                    ("L", 1e-11, -1e-6, 1e-11), ("I", 1e-10, 0.0, 1e-10)])
def test_x3p_roundtrip_honours_types_increments_offsets_and_mask(tmp_path: Path, surf, dtype, inc, off, atol) -> None:
    p = x3p.write(tmp_path / "h.x3p", surf.z, (2e-6, 3e-6), surf.mask, dtype, inc, off)
    hm = heightmap.load(p)
    _same(hm, surf, atol=atol)
    assert hm.pitch == (2e-6, 3e-6) and hm.source["z_data_type"] == dtype and hm.source["valid_points_link"]
    with pytest.raises(UrushiInputError, match="carry their units"):
        heightmap.load(p, height_unit="um")


def _x3p_with(tmp_path: Path, edit=None, extra=None, name="bad.x3p", compress=zipfile.ZIP_DEFLATED) -> Path:
    good = x3p.write(tmp_path / "good.x3p", np.zeros((4, 5)), (1e-6, 1e-6))
    with zipfile.ZipFile(good) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    if edit:
        members["main.xml"] = edit(members["main.xml"].decode()).encode()
    members.update(extra or {})
    out = tmp_path / name
    with zipfile.ZipFile(out, "w", compression=compress) as zf:
        for n, b in members.items():
            zf.writestr(n, b)
    return out


@pytest.mark.parametrize("make, message", [
    (lambda t: _x3p_with(t, extra={"../../evil.txt": b"x"}), "path traversal"),
    (lambda t: _x3p_with(t, edit=lambda s: s.replace("bindata/data.bin</PointDataLink>",
                                                     "../../etc/passwd</PointDataLink>")), "path traversal"),
    (lambda t: _x3p_with(t, edit=lambda s: s.replace("bindata/data.bin</PointDataLink>",
                                                     "bindata/zeros.bin</PointDataLink>"),
                         extra={"bindata/zeros.bin": bytes(64 << 20)}), "zip bomb"),
    (lambda t: _x3p_with(t, edit=lambda s: s.replace("<?xml version=\"1.0\" encoding=\"UTF-8\"?>",
                                                     '<?xml version="1.0"?><!DOCTYPE p [<!ENTITY a "aaaa">]>')),
     "DOCTYPE"),
    (lambda t: _x3p_with(t, edit=lambda s: s.replace("<SizeX>5</SizeX>", "<SizeX>6</SizeX>")), "holds 160 bytes"),
    (lambda t: _x3p_with(t, edit=lambda s: s.replace("<FeatureType>SUR", "<FeatureType>PRF")), "not a surface"),
    (lambda t: _x3p_with(t, edit=lambda s: s.replace("<DataType>D</DataType><Increment>1.0",
                                                     "<DataType>Q</DataType><Increment>1.0")), "data type"),
    (lambda t: _x3p_with(t, extra={"bindata/data.bin": bytes(159) + b"\x01"}), "MD5"),
    (lambda t: _x3p_with(t, edit=lambda s: s.replace("<SizeZ>1</SizeZ>", "<SizeZ>2</SizeZ>")), "SizeZ = 1"),
])
def test_hostile_or_broken_x3p_is_refused(tmp_path: Path, make, message: str) -> None:
    with pytest.raises(UrushiInputError, match=message):
        heightmap.load(make(tmp_path))


def test_x3p_size_budget_and_not_a_zip(tmp_path: Path) -> None:
    p = x3p.write(tmp_path / "h.x3p", np.zeros((50, 50)), (1e-6, 1e-6))
    with pytest.raises(UrushiInputError, match="budget|inflates to more"):
        heightmap.load(p, max_bytes=10_000)
    q = tmp_path / "n.x3p"
    q.write_bytes(b"not a zip")
    with pytest.raises(UrushiInputError, match="not a ZIP"):
        heightmap.load(q)


def test_x3p_inline_datalist(tmp_path: Path) -> None:
    def inline(s: str) -> str:
        start = s.index("<DataLink>")
        end = s.index("</DataLink>") + len("</DataLink>")
        values = "".join(f"<Datum>{v}</Datum>" if v == v else "<Datum/>" for v in [1e-6] * 19 + [float("nan")])
        return s[:start] + f"<DataList>{values}</DataList>" + s[end:]
    hm = heightmap.load(_x3p_with(tmp_path, edit=inline))
    assert hm.n_valid == 19 and hm.z[0, 0] == 1e-6


def _npy_header(path: Path, shape: tuple[int, int], dtype: str, data: bytes = b"") -> Path:
    with open(path, "wb") as f:
        np.lib.format.write_array_header_1_0(f, {"descr": dtype, "fortran_order": False, "shape": shape})
        f.write(data)
    return path


@pytest.mark.parametrize("make, message", [
    (lambda p: p.write_bytes(b"\x93NUMPY\x01\x00\x10\x00{'descr': oops}\n"), r"not a plain numeric \.npy array"),
    (lambda p: p.write_bytes(b"\x93NUMPY\x07\x00" + bytes(20)), r"not a plain numeric \.npy array .*version"),
    # found by tools/fuzz.py (npy case 154 of 200): a NUL byte inside the header dict
    (lambda p: p.write_bytes(b"\x93NUMPY\x01\x00\x10\x00{'descr': '\x00'}\n"), r"not a plain numeric \.npy array"),
    (lambda p: p.write_bytes(b"\x93NUMPY\x01\x00\x00\x04" + b"(" * 1000 + b"\n" + bytes(23)),
     r"not a plain numeric \.npy array"),
    (lambda p: _npy_header(p, (100_000, 100_000), "<f8", bytes(64)),
     r"h\.npy: \.npy header declares 100000 x 100000 values \(80000000000 bytes\) but the file holds 64 data bytes"),
    (lambda p: _npy_header(p, (4, 5, 6), "<f8", bytes(960)), r"shape \(4, 5, 6\), need a 2-D grid"),
    (lambda p: _npy_header(p, (4, 5), "<U3", bytes(240)), r"not a plain numeric \.npy array \(it holds <U3\)"),
])
def test_corrupt_or_lying_npy_is_refused_before_allocating(tmp_path: Path, make, message: str) -> None:
    p = tmp_path / "h.npy"
    make(p)
    with pytest.raises(UrushiInputError, match=message):
        heightmap.load(p, height_unit="um", pitch=1e-6)


def test_npy_larger_than_the_memory_limit_is_refused_before_reading(tmp_path: Path, monkeypatch) -> None:
    p = _npy_header(tmp_path / "big.npy", (20_000, 20_000), "|u1")
    with open(p, "r+b") as f:  # a sparse file of the declared length: nothing is really written
        f.truncate(p.stat().st_size + 20_000 * 20_000)
    monkeypatch.setenv("URUSHI_MAX_MEMORY_GIB", "0.5")
    with pytest.raises(UrushiInputError,
                       match=r"big\.npy: reading its 20000 x 20000 height map needs about 14\.90 GiB"):
        heightmap.load(p, height_unit="um", pitch=1e-6)


def _exr(path: Path, z: np.ndarray) -> Path:
    from urushi.core.util.oiio import openimageio

    oiio = openimageio()
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(z.shape[1], z.shape[0], 1, oiio.FLOAT))
    out.write_image(z.astype(np.float32)[..., None])
    out.close()
    return path


@pytest.mark.parametrize("ext", ["exr", "tif"])
@pytest.mark.parametrize("damage", ["truncate", "garble"])
def test_truncated_or_corrupt_float_image_is_one_clear_error(tmp_path: Path, ext: str, damage: str) -> None:
    good = _exr(tmp_path / f"good.{ext}", np.random.default_rng(0).normal(size=(64, 80)))
    data = bytearray(good.read_bytes())
    if damage == "truncate":
        data = data[: len(data) // 2]
    else:
        data[len(data) // 3: len(data) // 3 + 600] = bytes([0xA5]) * 600
    p = tmp_path / f"bad.{ext}"
    p.write_bytes(bytes(data))
    try:
        hm = heightmap.load(p, height_unit="um", pitch=1e-6)
    except UrushiInputError as exc:
        assert str(exc).startswith("bad.") and "\n" not in str(exc)
    else:  # a garbled stretch inside uncompressed pixels is still a readable image: never a crash
        assert damage == "garble" and hm.shape == (64, 80)


def test_text_with_non_utf8_bytes(tmp_path: Path) -> None:
    p = tmp_path / "h.csv"
    p.write_bytes(b"heights in \xb5m\n1,2,3\n4,5,6\n7,8,9\n")  # Latin-1 micro sign in the header
    hm = heightmap.load(p, height_unit="um", pitch=1e-6)
    assert hm.source["header"] == ["heights in \u00b5m"] and hm.n_valid == 9
    p.write_bytes(b"1,2,3\n4,\xff5,6\n7,8,9\n")
    with pytest.raises(UrushiInputError, match=r"h\.csv: line 2 is not numbers"):
        heightmap.load(p, height_unit="um", pitch=1e-6)


def test_text_field_over_128_kib_is_not_a_number(tmp_path: Path) -> None:
    p = tmp_path / "h.csv"
    p.write_text("1,2,3\n4,5,6\n7," + "8" * (128 * 1024 + 1) + ",9\n")
    with pytest.raises(UrushiInputError, match=r"h\.csv: line 3 is not numbers \('7,888"):
        heightmap.load(p, height_unit="um", pitch=1e-6)
    p.write_text("1,2,3\n" + "4" * (5 << 20) + "\n")
    with pytest.raises(UrushiInputError, match=r"line 2 is longer than 4194304 characters"):
        heightmap.load(p, height_unit="um", pitch=1e-6)


def test_text_table_is_refused_when_it_reaches_the_memory_limit(tmp_path: Path, monkeypatch) -> None:
    # The 12 M-value case scaled down: at 0.002 GiB the budget is 53 687 values (40 bytes each).
    monkeypatch.setenv("URUSHI_MAX_MEMORY_GIB", "0.002")
    p = tmp_path / "h.csv"
    row = ",".join(["1.5"] * 300) + "\n"
    p.write_text(row * 200)
    with pytest.raises(UrushiInputError, match=r"h\.csv: reading its table of about 6e\+04 values \(more than 53687 by "
                                               r"line 179\) needs about 0\.00 GiB of memory, more than the limit"):
        heightmap.load(p, height_unit="um", pitch=1e-6)
    p.write_text(row * 150)
    assert heightmap.load(p, height_unit="um", pitch=1e-6).shape == (150, 300)


@pytest.mark.parametrize("kind, message", [("dir", "a folder, not a file"),
                                           ("fifo", r"not a regular file \(a FIFO, socket or device\)"),
                                           ("loop", r"a symbolic link that leads nowhere \(dangling or a loop\)")])
def test_a_folder_fifo_or_link_loop_is_named_for_what_it_is(tmp_path: Path, kind: str, message: str) -> None:
    import os

    p = tmp_path / "scan.csv"
    if kind == "dir":
        p.mkdir()
    elif kind == "fifo":
        os.mkfifo(p)
    else:
        p.symlink_to(tmp_path / "other.csv")
        (tmp_path / "other.csv").symlink_to(p)
    with pytest.raises(UrushiInputError, match=message):
        heightmap.load(p, height_unit="um", pitch=1e-6)
