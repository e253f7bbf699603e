"""Zygo Mx .datx (HDF5): heights, pitch and mask against the peer SurfaceTopography; refusals.

No public .datx from a real instrument exists (docs/roughness.md). tests/data/datx/mx_layout.datx
is a file in the layout Mx writes (tests/core/datx_writer.py), and tests/data/datx/peer.json is
SurfaceTopography 1.25.0's reading of it (tools/peer_datx.py says how it was made).
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from urushi.cli import main
from urushi.core import heightmap
from urushi.core.util.errors import UrushiInputError

from .datx_writer import SURFACE, write_datx

DATA = Path(__file__).resolve().parents[1] / "data" / "datx"


def _z(ny: int = 12, nx: int = 16) -> np.ndarray:
    y, x = np.mgrid[0:ny, 0:nx]
    return 50.0 * np.sin(x / 3.0) + 20.0 * np.cos(y / 2.0)


def test_heights_pitch_and_mask_equal_surfacetopography() -> None:
    peer = json.loads((DATA / "peer.json").read_text(encoding="utf-8"))
    hm = heightmap.load(DATA / "mx_layout.datx")
    z = np.where(hm.mask, hm.z, np.nan) if hm.mask is not None else hm.z
    assert list(z.shape) == peer["shape"]
    assert hashlib.sha256(np.ascontiguousarray(z, dtype=np.float64).tobytes()).hexdigest() == peer["sha256_float64"]
    assert int(np.isnan(z).sum()) == peer["n_invalid"] == z.size - hm.n_valid
    assert sorted(hm.pitch) == sorted(peer["pitch_per_axis_m"])
    assert hm.source["units_from"] == "file"


def test_units_are_read_from_the_file(tmp_path: Path) -> None:
    z = _z()
    nm = heightmap.load(write_datx(tmp_path / "nm.datx", z, (2e-6, 3e-6), unit="NanoMeters"))
    um = heightmap.load(write_datx(tmp_path / "um.datx", z / 1000.0, (2e-6, 3e-6), unit="MicroMeters"))
    np.testing.assert_allclose(nm.z, z * 1e-9, rtol=1e-15)
    np.testing.assert_allclose(um.z, nm.z, rtol=1e-12)
    assert nm.pitch == (2e-6, 3e-6)                            # X converter → columns (Gwyddion's reading)


def test_roughness_cli_reads_datx_without_unit_flags(capfd: pytest.CaptureFixture[str]) -> None:
    assert main(["--json", "--quiet", "roughness", str(DATA / "mx_layout.datx")]) == 0
    result = json.loads(capfd.readouterr().out)
    assert result["n_points"] == 48 * 64 and result["n_invalid_heights"] == 3 and 0.0 < result["R"] < 1.0


@pytest.mark.parametrize("change, message", [
    (dict(unit="Waves", z_unit="Waves"), r"Unit is 'Waves', not a length unit"),
    (dict(unit="NanoMeters", z_unit="MicroMeters"), r"Z Converter \(HeightCat, MicroMeters\) does not agree"),
    (dict(metadata=False), r"without the /MetaData table"),
])
def test_files_it_cannot_read_rightly_are_refused(tmp_path: Path, change: dict, message: str) -> None:
    p = write_datx(tmp_path / "scan.datx", _z(), (2e-6, 2e-6), **change)
    with pytest.raises(UrushiInputError, match=rf"^scan\.datx: .*{message}"):
        heightmap.load(p)


def test_links_to_other_files_are_refused(tmp_path: Path) -> None:
    write_datx(tmp_path / "other.datx", _z(), (2e-6, 2e-6))
    p = write_datx(tmp_path / "scan.datx", _z(), (2e-6, 2e-6))
    with h5py.File(p, "a") as h5:
        del h5[f"/Data/Surface/{SURFACE}"]
        h5[f"/Data/Surface/{SURFACE}"] = h5py.ExternalLink(str(tmp_path / "other.datx"), f"/Data/Surface/{SURFACE}")
    with pytest.raises(UrushiInputError, match=r"is a link to another file; refused"):
        heightmap.load(p)


def test_external_raw_storage_is_refused(tmp_path: Path) -> None:
    (tmp_path / "raw.bin").write_bytes(np.zeros(12 * 16).tobytes())
    p = write_datx(tmp_path / "scan.datx", _z(), (2e-6, 2e-6))
    with h5py.File(p, "a") as h5:
        attrs = dict(h5[f"/Data/Surface/{SURFACE}"].attrs)
        del h5[f"/Data/Surface/{SURFACE}"]
        ds = h5.create_dataset(f"/Data/Surface/{SURFACE}", (12, 16), "f8", external=[(str(tmp_path / "raw.bin"), 0,
                                                                                        12 * 16 * 8)])
        ds.attrs.update(attrs)
    with pytest.raises(UrushiInputError, match=r"reads its values from other files; refused"):
        heightmap.load(p)


@pytest.mark.parametrize("cut", [8, 100, 1000, -200])
def test_truncated_and_damaged_containers_give_one_message(tmp_path: Path, cut: int) -> None:
    raw = (DATA / "mx_layout.datx").read_bytes()
    p = tmp_path / "scan.datx"
    p.write_bytes(raw[:cut] if cut > 0 else raw[:cut] + bytes(-cut))
    with pytest.raises(UrushiInputError, match=r"^scan\.datx: "):
        heightmap.load(p)


def test_a_lying_shape_is_refused_before_reading(tmp_path: Path) -> None:
    p = tmp_path / "scan.datx"
    write_datx(p, np.zeros((2, 2)), (2e-6, 2e-6))
    with h5py.File(p, "a") as h5:
        attrs = dict(h5[f"/Data/Surface/{SURFACE}"].attrs)
        del h5[f"/Data/Surface/{SURFACE}"]
        ds = h5.create_dataset(f"/Data/Surface/{SURFACE}", (200_000, 200_000), "f8", chunks=(64, 64),
                               compression="gzip")
        ds.attrs.update(attrs)
    with pytest.raises(UrushiInputError, match=r"memory"):
        heightmap.load(p)


def test_missing_h5py_says_how_to_get_it(tmp_path: Path) -> None:
    # A real interpreter in which `import h5py` fails, as in a Python without the package.
    code = ("import sys; sys.modules['h5py'] = None\n"
            "from urushi.cli import main\n"
            f"sys.exit(main(['--quiet', 'roughness', {str(DATA / 'mx_layout.datx')!r}]))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "urushi: error: mx_layout.datx: reading Zygo .datx needs the h5py package, which this installation lacks: "
        "`pip install h5py` (the Urushi extension bundles it), or export the map from Mx as .x3p or MetroPro .dat"]
    assert done.stdout == ""
