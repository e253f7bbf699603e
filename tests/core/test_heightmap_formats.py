"""The height-map format registry and the vendor readers on synthesized and hostile files.

Keyence has no public sample file: VK4/VK6 files are built here byte by byte from the layout
and read by both Urushi and surfalize 0.19.2 (the independent reading, test env only); compressed
SUR and binary SDF come from surfalize's own writers. Real files: tests/realdata/.
"""

from __future__ import annotations

import argparse
import io
import json
import struct
import zipfile
from pathlib import Path

import numpy as np
import pytest
from surfalize import Surface
from surfalize.file.common import FileHandler

from urushi.cli import main
from urushi.cli import roughness as cli_roughness
from urushi.core import heightmap
from urushi.core.heightmap import formats, readers
from urushi.core.util.errors import UrushiInputError

ROOT = Path(__file__).resolve().parents[2]


def test_cli_choices_filter_and_docs_come_from_the_registry() -> None:
    parser = argparse.ArgumentParser()
    cli_roughness.add_arguments(parser)
    choices = next(a.choices for a in parser._actions if a.dest == "format")
    assert tuple(choices) == formats.names()
    assert all(f"*{ext}" in formats.FILTER_GLOB.split(";") for f in formats.FORMATS.values() for ext in f.extensions)
    assert all(ext in cli_roughness.HELP for ext in formats.EXTENSIONS)
    docs = (ROOT / "docs" / "roughness.md").read_text(encoding="utf-8")
    assert formats.docs_table() in docs, "paste formats.docs_table() into docs/roughness.md"


def test_unit_rules(tmp_path: Path) -> None:
    p = tmp_path / "s.tmd"
    _tmd(p, np.ones((4, 5), np.float32), 2.0, 3.0)
    hm = heightmap.load(p)
    assert hm.pitch == pytest.approx((0.4e-6, 0.75e-6)) and hm.source["units_from"] == "file"
    for kw in ({"height_unit": "um"}, {"pitch": 1e-6}, {"xy_unit": "mm"}):
        with pytest.raises(UrushiInputError, match="tmd files carry their units and pitch"):
            heightmap.load(p, **kw)
    with pytest.raises(UrushiInputError, match=r"unknown format 'vk5'; use .*--format"):
        heightmap.load(p, format="vk5")


def _tmd(path: Path, z: np.ndarray, length_x: float, length_y: float) -> None:
    ny, nx = z.shape
    head = b"Binary TrueMap Data File v2.0\r\n\x00" + b" " * 21 + b"\r\n\x00"
    path.write_bytes(head + struct.pack("<2I4f", nx, ny, length_x, length_y, 0, 0) + z.astype("<f4").tobytes())


def _vk4(codes: np.ndarray, pitch_pm: tuple[int, int], z_pm: int, bits: int = 32) -> bytes:
    """A minimal VK4: header, offset table, measurement conditions, height layer, empty strings."""
    ny, nx = codes.shape
    conditions, layer = 100, 400
    strings = layer + 796 + codes.size * bits // 8
    table = struct.pack("<4I8xI8x8I", conditions, 0, 0, 0, layer, 0, 0, 0, 0, 0, 0, 0, strings)
    head = b"VK4_" + bytes(8) + table
    cond = bytearray(300)
    struct.pack_into("<7I", cond, 0, 300, 2024, 5, 17, 10, 30, 0)
    struct.pack_into("<3I", cond, 168, *pitch_pm, z_pm)
    body = struct.pack("<7I", nx, ny, bits, 0, codes.size * bits // 8, 0, 0) + bytes(768)
    data = codes.astype("<u4" if bits == 32 else "<u2").tobytes()
    out = head.ljust(conditions, b"\0") + bytes(cond)
    return out.ljust(layer, b"\0") + body + data + struct.pack("<2I", 0, 0)


def _same_as_surfalize(path: Path) -> None:
    peer = FileHandler(path).read()
    hm = heightmap.load(path)
    assert np.array_equal(hm.z, np.asarray(peer.data, dtype=np.float64) * 1e-6, equal_nan=True)
    assert hm.pitch == (peer.step_x * 1e-6, peer.step_y * 1e-6)


@pytest.mark.parametrize("bits", [16, 32])
def test_keyence_vk4_and_vk6_equal_surfalize(tmp_path: Path, bits: int) -> None:
    codes = np.random.default_rng(bits).integers(0, 60000, (7, 9))
    raw = _vk4(codes, (138_000, 139_500), 1_000 + bits)
    (tmp_path / "a.vk4").write_bytes(raw)
    _same_as_surfalize(tmp_path / "a.vk4")
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("Vk4File", raw)
    (tmp_path / "a.vk6").write_bytes(buf.getvalue())
    _same_as_surfalize(tmp_path / "a.vk6")
    assert heightmap.load(tmp_path / "a.vk6").pitch == pytest.approx((0.138e-6, 0.1395e-6), rel=1e-12)  # pm in the file


@pytest.mark.filterwarnings("ignore:The surface has different pixel size:UserWarning")  # surfalize, on purpose
def test_compressed_sur_and_binary_sdf_written_by_surfalize(tmp_path: Path) -> None:
    z = np.random.default_rng(1).normal(0, 0.05, (30, 40))
    z[3, 4] = np.nan
    surface = Surface(z, 0.5, 0.75)
    for name, kw in (("c.sur", {"compressed": True}), ("u.sur", {}), ("b.sdf", {"binary": True}),
                     ("a.sdf", {"binary": False})):
        surface.save(tmp_path / name, **kw)
        _same_as_surfalize(tmp_path / name)
        assert heightmap.load(tmp_path / name).n_valid == z.size - 1


def _lie(path: Path, data: bytes, offset: int, fmt: str, *values) -> Path:
    raw = bytearray(data)
    struct.pack_into(fmt, raw, offset, *values)
    path.write_bytes(bytes(raw))
    return path


@pytest.mark.parametrize("name, offset, fmt, values, message", [
    ("s.vk4", 400, "<5I", (20_000, 20_000, 16, 0, 800_000_000),
     r"s\.vk4: the VK4 height layer declares 20000 x 20000 points \(800000000 bytes\) but the file has 1456 bytes"),
    ("s.vk4", 408, "<I", (24,), r"height layer declares 9 x 7 points of 24 bits"),
    ("s.vk4", 168 + 100, "<I", (0,), r"carries no usable scale"),
    ("s.vk4", 36, "<I", (1 << 30,), r"the VK4 height layer needs bytes"),
    ("s.tmd", 56, "<2I", (65536, 65536), r"s\.tmd: the TMD header declares 65536 x 65536 points \(17179869184 "),
    ("s.tmd", 56, "<I", (4,), r"holds 80 data bytes, its header declares 4 x 4"),
])
def test_lying_headers_are_refused_before_allocating(tmp_path: Path, name, offset, fmt, values, message) -> None:
    if name.endswith("vk4"):
        data = _vk4(np.arange(63).reshape(7, 9), (1000, 1000), 10)
    else:
        _tmd(tmp_path / "good.tmd", np.ones((4, 5), np.float32), 1.0, 1.0)
        data = (tmp_path / "good.tmd").read_bytes()
    with pytest.raises(UrushiInputError, match=message):
        heightmap.load(_lie(tmp_path / name, data, offset, fmt, *values))


def test_a_file_larger_than_the_memory_limit_is_not_read(tmp_path: Path, monkeypatch) -> None:
    p = tmp_path / "huge.plu"
    with open(p, "wb") as f:  # sparse: 600 MiB declared, nothing written
        f.truncate(600 << 20)
    monkeypatch.setenv("URUSHI_MAX_MEMORY_GIB", "0.5")
    with pytest.raises(UrushiInputError, match=r"huge\.plu: reading the file needs about 0\.59 GiB of memory"):
        heightmap.load(p)


def test_vk6_zip_damage_is_one_clear_error(tmp_path: Path) -> None:
    raw = _vk4(np.arange(63).reshape(7, 9), (1000, 1000), 10)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("Other", raw)
    (tmp_path / "a.vk6").write_bytes(buf.getvalue())
    with pytest.raises(UrushiInputError, match="no 'Vk4File' member"):
        heightmap.load(tmp_path / "a.vk6")
    (tmp_path / "b.vk6").write_bytes(b"PK\x03\x04" + bytes(40))
    with pytest.raises(UrushiInputError, match=r"b\.vk6: the VK6 ZIP cannot be read"):
        heightmap.load(tmp_path / "b.vk6")


def test_sur_header_lies(tmp_path: Path) -> None:
    Surface(np.random.default_rng(0).normal(size=(6, 8)), 1.0, 1.0).save(tmp_path / "g.sur")
    data = (tmp_path / "g.sur").read_bytes()
    # byte offsets in the 512-byte header: studiable type 18, points per line 108, total points 116,
    # comment length 334, unit of the z step 212
    cases = [(_lie(tmp_path / "n.sur", data, 334, "<h", -5), "comment -5"),
             (_lie(tmp_path / "t.sur", data, 18, "<h", 1), "studiable type 1 is not a surface"),
             (_lie(tmp_path / "p.sur", data, 116, "<i", 7), "declares 7 points for a 8 x 6 grid"),
             (_lie(tmp_path / "w.sur", data, 108, "<i", 1 << 20),
              "declares 1048576 x 6 points \\(25165824 bytes\\) but the file has 704"),
             (_lie(tmp_path / "u.sur", data, 212, "<4s", b"inch"), "the height unit 'inch' is not a length unit"),
             (_lie(tmp_path / "c.sur", data, 0, "<12s", b"DSCOMPRESSED"),
              "compressed data directory of .* streams needs")]
    for path, message in cases:
        with pytest.raises(UrushiInputError, match=message):
            heightmap.load(path)
    # Gwyddion writes surfaces as studiable type 1 (profile) named SCRATCH by csm: read, as surfalize does
    gwy = _lie(tmp_path / "gwy.sur", _lie(tmp_path / "x.sur", data, 18, "<h", 1).read_bytes(), 20, "<30s30s",
               b"SCRATCH".ljust(30), b"csm".ljust(30))
    _same_as_surfalize(gwy)


def test_nms_without_a_height_range_is_refused(tmp_path: Path) -> None:
    raw = bytearray(3468 + 2 * 16)
    struct.pack_into("<2d", raw, 16, 5.0, 1.0)
    struct.pack_into("<2I2d", raw, 1368, 4, 4, 100.0, 100.0)
    raw[1076:1092] = b"2024-05-17 10:30"  # surfalize parses the date
    (tmp_path / "r.nms").write_bytes(bytes(raw))
    with pytest.raises(UrushiInputError, match=r"r\.nms: height range 5 \.\. 1 um is not a range"):
        heightmap.load(tmp_path / "r.nms")
    struct.pack_into("<2d", raw, 16, 1.0, 5.0)
    (tmp_path / "r.nms").write_bytes(bytes(raw))
    _same_as_surfalize(tmp_path / "r.nms")


def _gwy_object(name: str, components: list[tuple[str, str, object]]) -> bytes:
    """Serialize one Gwyddion object (type letters as in the format; arrays as numpy arrays)."""
    body = b""
    for key, letter, value in components:
        body += key.encode() + b"\0" + letter.encode()
        if letter == "o":
            body += value
        elif letter == "s":
            body += value.encode() + b"\0"
        elif letter == "D":
            body += struct.pack("<I", value.size) + value.astype("<f8").tobytes()
        else:
            body += struct.pack({"i": "<i", "d": "<d", "b": "<b"}[letter], value)
    return name.encode() + b"\0" + struct.pack("<I", len(body)) + body


def _gwy_field(z: np.ndarray, xreal: float, yreal: float, unit_xy: str = "m", unit_z: str | None = "m") -> bytes:
    units = [("si_unit_xy", "o", _gwy_object("GwySIUnit", [("unitstr", "s", unit_xy)]))]
    if unit_z is not None:
        units.append(("si_unit_z", "o", _gwy_object("GwySIUnit", [("unitstr", "s", unit_z)])))
    return _gwy_object("GwyDataField", [("xres", "i", z.shape[1]), ("yres", "i", z.shape[0]),
                                        ("xreal", "d", xreal), ("yreal", "d", yreal), *units, ("data", "D", z.ravel())])


def _gwy(channels: list[tuple[str, bytes]], mask: tuple[int, np.ndarray] | None = None) -> bytes:
    comps: list[tuple[str, str, object]] = []
    for i, (title, field) in enumerate(channels):
        comps += [(f"/{i}/data/title", "s", title), (f"/{i}/data", "o", field)]
    if mask is not None:
        comps.append((f"/{mask[0]}/mask", "o", _gwy_field(mask[1], 1.0, 1.0)))
    return b"GWYP" + _gwy_object("GwyContainer", comps)


def test_gwyddion_height_channel_units_and_mask_equal_surfalize(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    z = rng.normal(0, 2e-8, (6, 9))
    mask = np.zeros((6, 9))
    mask[2, 3] = 1.0
    channels = [("Intensity", _gwy_field(rng.normal(size=(6, 9)), 1e-4, 1e-4, unit_z=None)),
                ("Amplitude", _gwy_field(rng.normal(size=(6, 9)), 1e-4, 1e-4, unit_z="V")),
                ("Height (topo)", _gwy_field(z, 9e-5, 6e-5, unit_xy="m", unit_z="m")),
                ("Other", _gwy_field(z * 2, 9e-5, 6e-5, unit_z="nm"))]
    p = tmp_path / "scan.gwy"
    p.write_bytes(_gwy(channels, mask=(2, mask)))
    _same_as_surfalize(p)
    hm = heightmap.load(p)
    assert hm.source["gwy_channel"] == 2 and hm.n_valid == z.size - 1
    assert hm.pitch == pytest.approx((1e-5, 1e-5), rel=1e-12)
    p.write_bytes(_gwy(channels[:2]))
    with pytest.raises(UrushiInputError, match="no channel with heights in a length unit"):
        heightmap.load(p)


@pytest.mark.parametrize("cut, message", [(10, r"a GWY name at byte 4 is not terminated"),
                                          (19, r"the size of GWY object 'GwyContainer' needs bytes 17\.\.21"),
                                          (30, r"GWY object 'GwyContainer' needs bytes 21\.\."),
                                          (None, "GWY object .GwyContainer. ends at byte 298, its size says 290")])
def test_gwyddion_damage_is_one_clear_error(tmp_path: Path, cut, message: str) -> None:
    raw = _gwy([("Height", _gwy_field(np.ones((3, 4)), 1e-6, 1e-6))])
    if cut is None:  # the container claims 8 bytes fewer than its components hold
        raw = raw[:17] + struct.pack("<I", struct.unpack_from("<I", raw, 17)[0] - 8) + raw[21:]
    else:
        raw = raw[:cut]
    (tmp_path / "bad.gwy").write_bytes(raw)
    with pytest.raises(UrushiInputError, match=message):
        heightmap.load(tmp_path / "bad.gwy")


def test_metropro_header_lies(tmp_path: Path) -> None:
    raw = bytearray(b"\x88\x1b\x03\x6f" + struct.pack(">HI", 1, 834) + bytes(834 - 10 + 4 * 12))
    struct.pack_into(">2H", raw, 68, 4, 3)                      # 4 x 3 phase counts, no intensity block
    struct.pack_into(">2f", raw, 164, 0.5, 633e-9)
    struct.pack_into(">f", raw, 176, 1.0)
    struct.pack_into(">f", raw, 184, 2e-6)
    (tmp_path / "ok.dat").write_bytes(bytes(raw))
    hm = heightmap.load(tmp_path / "ok.dat")
    assert hm.shape == (3, 4) and hm.pitch == pytest.approx((2e-6, 2e-6)) and hm.source["phase_res"] == 0
    for offset, fmt, value, message in [(218, ">h", 7, "phase resolution 7"), (184, ">f", 0.0, "lateral resolution 0"),
                                        (68, ">2H", (400, 300), "declares 400 x 300 points"),
                                        (60, ">I", 10, "intensity block declares 10 bytes")]:
        bad = bytearray(raw)
        struct.pack_into(fmt, bad, offset, *(value if isinstance(value, tuple) else (value,)))
        (tmp_path / "bad.dat").write_bytes(bytes(bad))
        with pytest.raises(UrushiInputError, match=message):
            heightmap.load(tmp_path / "bad.dat")


def test_a_noise_reference_with_its_own_units_beside_a_bare_grid(tmp_path: Path, capfd) -> None:
    real = ROOT / "tests" / "data" / "realdata" / "heightmaps" / "surfalize_test_1.tmd"
    ref = heightmap.load(real)
    grid = readers.save_grid(tmp_path / "scan.csv", ref.z, "um")
    code = main(["roughness", str(grid), "--height-unit", "um", "--pitch-um", repr(ref.pitch[0] * 1e6),
                 "--noise-reference", str(real), "--normals", "gradient", "--json"])
    out, err = capfd.readouterr()
    assert code == 0, err
    result = json.loads(out)
    assert result["noise_source"] == "reference-scan" and result["R_noise_floor"] == pytest.approx(result["R"], rel=1e-6)
