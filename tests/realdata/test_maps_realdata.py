"""``urushi maps`` on real instrument files (tests/data/realdata/heightmaps, SOURCES.md there)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from urushi.cli import main
from urushi.core import heightmap
from urushi.core.maps import files, make_maps

DATA = Path(__file__).resolve().parent.parent / "data" / "realdata" / "heightmaps"


def test_total_spread_of_the_maps_is_the_roughness_of_the_scan() -> None:
    """A Sensofar PLU without invalid points: the maps' R_total and ``roughness`` (plane, pca k = 6) are one
    computation on the same normals, and the split conserves R² (0.3 % at R = 0.68: noise-dominated)."""
    hm = heightmap.load(DATA / "surfalize_test_1.plu")
    R = heightmap.roughness(hm, detrend="plane", keep_arrays=False).R
    sep = make_maps(hm, tileable="none").separation
    assert sep["R_total"] == pytest.approx(R, rel=1e-12)
    assert abs(sep["conservation_defect"]) < 0.01


def test_a_scan_with_holes_and_steep_slopes_through_the_cli(tmp_path: Path, capfd) -> None:
    """The Sensofar bullet land (x3p with invalid points, R ≈ 0.4): holes filled, every map written, and the
    small-slope identity's failure reported, not hidden (docs/maps.md)."""
    out = tmp_path / "maps"
    assert main(["maps", str(DATA / "x3ptools_sample-land.x3p"), "-o", str(out), "--json", "--quiet"]) == 0
    result = json.loads(capfd.readouterr().out)
    assert sorted(p.name for p in out.iterdir()) == sorted(files.NAMES)
    assert result["statistics"]["points_without_normal"] == 0
    assert result["separation"]["conservation_defect"] > 0.1
    assert result["pitch_m"] == pytest.approx([2.58e-6, 2.58e-6])
