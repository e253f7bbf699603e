"""The maps against the scanned geometry itself (addon/maps_check.py; docs/maps.md "Check"), small sizes:
a 96 × 96 tile (0.19 mm at 2 µm) in a 48 × 48 flat capture, 64 samples. The full size is bench_maps."""

from __future__ import annotations

import math

import pytest

import bpy  # noqa: F401,E402  (required: tests/bpy fail loudly without it)

from urushi.addon import maps_check  # noqa: E402
from urushi.core.heightmap import make_heightmap  # noqa: E402
from urushi.core.maps import files, make_maps  # noqa: E402
from urushi.core.synthetic import textured  # noqa: E402

COAT = 0.01


def test_maps_and_geometry_give_the_same_highlight(empty_scene, tmp_path) -> None:
    s = textured.two_scale((96, 96), micro_length=10e-6, meso_length=40e-6)
    ms = make_maps(make_heightmap(s.z, s.pitch), window_m=24e-6, tileable="periodic", normals="gradient",
                   m_from="geometric", coat_m=COAT)
    files.write(ms, tmp_path)
    check = maps_check.geometry_vs_maps(tmp_path, ms.height, s.pitch, COAT, width=48, deg_per_px=0.4, samples=64)
    geo, maps = check["geometry"], check["maps"]
    expected = math.hypot(ms.separation["R_total"], COAT)
    print(f"geometry m = {geo.m:.5f} ± {geo.m_stderr:.5f} ({geo.seconds:.2f} s), maps m = {maps.m:.5f} "
          f"({maps.seconds:.2f} s), √(R² + m_c²) = {expected:.5f}; profile RMSE {100 * check['profile_rmse']:.1f} %, "
          f"image RMSE {100 * check['image_rmse']:.1f} % of the peak (Blender {bpy.app.version_string})")
    assert check["m_ratio"] == pytest.approx(1.0, abs=0.05)  # issue 19: within 5 %
    assert check["image_rmse"] < 0.06
    # neither render is the other by construction: both are near the spread the scan holds
    for m in (geo.m, maps.m):
        assert m == pytest.approx(expected, rel=0.08)


def test_tile_mesh_is_the_height_map_at_its_pitch(empty_scene) -> None:
    s = textured.two_scale((8, 12), micro_length=4e-6, meso_length=10e-6)
    mesh = maps_check.tile_mesh(s.z, s.pitch)
    assert len(mesh.vertices) == 9 * 13 and len(mesh.polygons) == 8 * 12
    v = mesh.vertices[13 * 2 + 3].co  # row 2, column 3
    assert (v.x, v.y, v.z) == pytest.approx((3 * 2e-6, 2 * 2e-6, s.z[2, 3]), rel=1e-6)
    assert mesh.vertices[13 * 8 + 12].co.z == pytest.approx(s.z[0, 0], rel=1e-6)  # the wrap-around corner
