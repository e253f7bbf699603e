"""Real instrument files: Urushi's readers give exactly surfalize 0.19.2's heights and pitch.

surfalize (GPL-3.0, pinned in requirements/pins.txt for the test environments only) is the
independent reading; its readers return micrometres, Urushi's heights are the same numbers
times 1e-6. Bit-identical means ``array_equal`` with NaN where surfalize has NaN.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from surfalize.file.common import FileHandler

from urushi.core import heightmap
from urushi.core.heightmap import formats
from urushi.core.util.errors import UrushiInputError

DATA = Path(__file__).resolve().parent.parent / "data" / "realdata" / "heightmaps"
VENDOR = sorted(p.name for p in DATA.iterdir() if formats.EXTENSIONS.get(p.suffix.lower()) not in (None, "x3p"))
ZYGO = "surfalize_test_1.dat"


def test_every_vendor_format_with_a_public_file_is_here() -> None:
    assert {formats.EXTENSIONS[Path(n).suffix] for n in VENDOR} == {"plu", "opd", "nms", "tmd", "sur", "sdf", "dat"}


@pytest.mark.parametrize("name", [n for n in VENDOR if n != ZYGO])
def test_heights_and_pitch_equal_surfalize_bit_for_bit(name: str) -> None:
    peer = FileHandler(DATA / name).read()
    hm = heightmap.load(DATA / name)
    want = np.asarray(peer.data, dtype=np.float64) * 1e-6
    assert hm.shape == want.shape
    assert np.array_equal(hm.z, want, equal_nan=True)
    assert np.array_equal(hm.mask, np.isfinite(want))
    assert hm.pitch == (peer.step_x * 1e-6, peer.step_y * 1e-6)
    assert hm.source["format"] == formats.EXTENSIONS[Path(name).suffix] and hm.source["units_from"] == "file"


def test_zygo_metropro_follows_the_reference_guide_where_surfalize_reads_8x() -> None:
    """phase_res = 1 is 32768 counts per wave (Reference Guide, Gwyddion, SurfaceTopography); surfalize uses 4096."""
    peer = FileHandler(DATA / ZYGO).read()
    hm = heightmap.load(DATA / ZYGO)
    assert hm.source["phase_res"] == 1 and hm.shape == (480, 640) and hm.n_valid == 307200
    np.testing.assert_allclose(hm.z, np.asarray(peer.data, dtype=np.float64) * 1e-6 / 8, rtol=1e-15, atol=0)
    assert hm.pitch == pytest.approx((peer.step_x * 1e-6, peer.step_y * 1e-6), rel=1e-15)
    # 8x the heights give exactly the peer values of ../shared/realdata/SOURCES.md (R 0.008105338238, Sq 0.10667985 um)
    eight = heightmap.roughness(hm.z * 8, hm.pitch, normals="gradient")
    assert eight.R == pytest.approx(0.008105338238, rel=1e-10) and eight.Sq_m == pytest.approx(0.10667985e-6, rel=1e-7)


def test_wyko_opd_keeps_its_anisotropic_pitch_and_invalid_points() -> None:
    hm = heightmap.load(DATA / "surfalize_test_1.opd")
    assert hm.pitch == pytest.approx((1.634e-6, 1.907e-6), rel=1e-3)
    assert hm.shape == (480, 736) and hm.shape[0] * hm.shape[1] - hm.n_valid == 809


@pytest.mark.parametrize("name", VENDOR)
def test_a_truncated_real_file_is_one_clear_error(tmp_path: Path, name: str) -> None:
    data = (DATA / name).read_bytes()
    for keep in (0, 7, 100, len(data) // 2):  # the height data of each file spans its middle byte
        p = tmp_path / name
        p.write_bytes(data[:keep])
        with pytest.raises(UrushiInputError) as err:
            heightmap.load(p)
        assert str(err.value).startswith(f"{name}: ") and "\n" not in str(err.value)


def _mutations(data: bytes, rng: np.random.Generator, n: int):
    """Seeded damage: flipped header bytes, 0xFF runs over header fields, cuts, a deleted stretch."""
    head = min(len(data), 4096)
    for i in range(n):
        raw = bytearray(data)
        kind = i % 4
        if kind == 0:
            for at in rng.integers(0, head, 4):
                raw[at] ^= int(rng.integers(1, 256))
        elif kind == 1:
            at = int(rng.integers(0, head - 4))
            raw[at:at + 4] = b"\xff\xff\xff\x7f"
        elif kind == 2:
            raw = raw[: int(rng.integers(0, len(raw)))]
        else:
            at = int(rng.integers(0, head))
            del raw[at:at + int(rng.integers(1, 64))]
        yield bytes(raw)


@pytest.mark.filterwarnings("error::RuntimeWarning")  # stderr stays one line: no numpy warnings
@pytest.mark.parametrize("name", VENDOR)
def test_seeded_header_mutations_give_a_height_map_or_one_clear_error(tmp_path: Path, name: str, monkeypatch) -> None:
    monkeypatch.setenv("URUSHI_MAX_MEMORY_GIB", "0.25")  # a lying size fails fast, never allocates GiB
    data = (DATA / name).read_bytes()
    outcomes = {"read": 0, "refused": 0}
    for i, raw in enumerate(_mutations(data, np.random.default_rng(sum(map(ord, name))), 40)):
        p = tmp_path / f"m{i}{Path(name).suffix}"
        p.write_bytes(raw)
        try:
            hm = heightmap.load(p)
        except UrushiInputError as exc:
            assert str(exc).startswith(f"{p.name}: ") and "\n" not in str(exc), str(exc)
            outcomes["refused"] += 1
        else:
            assert hm.n_valid > 0 and all(np.isfinite(hm.pitch)) and min(hm.pitch) > 0
            outcomes["read"] += 1
    assert outcomes["refused"] >= 10, outcomes  # cuts and lying sizes must be noticed
