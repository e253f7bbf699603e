"""The paper's recipe: analysis region after detrending, ``--recipe paper``, Sdq difference schemes (issue 14)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from urushi.cli import main
from urushi.core import heightmap
from urushi.core.heightmap import statistics as St
from urushi.core.synthetic import surfaces as S
from urushi.core.util.errors import UrushiInputError


@pytest.fixture(scope="module")
def scan():
    """A 251 x 251 paper-like scan at 2 um with a gentle bow (the form a detrend removes)."""
    surf = S.paper_like("acrylic", shape=(251, 251), correlation_length=30e-6)
    x, y = S.coordinates(surf.z.shape, surf.pitch)
    return surf.z + 2e-3 * ((x - x.mean()) ** 2 + (y - y.mean()) ** 2), surf.pitch


def test_region_counts_only_its_points_of_the_whole_map_computation(scan) -> None:
    z, pitch = scan
    full = heightmap.roughness(z, pitch, detrend="moving-average:51")
    region = (40, 60, 150, 90)
    res = heightmap.roughness(z, pitch, detrend="moving-average:51", region=region, keep_arrays=False)
    inside = np.zeros(z.shape, bool)
    inside[60:150, 40:190] = True
    expected = St.spread(full.normals[full.normal_mask & inside])
    assert res.R == pytest.approx(expected.R, rel=1e-13) and res.n_valid == 150 * 90 == res.n_points
    assert res.settings["region"] == list(region) and res.settings["detrend"] == "moving-average:51"
    cropped = heightmap.roughness(z, pitch, detrend="moving-average:51", crop=region, keep_arrays=False)
    assert cropped.n_valid < res.n_valid  # a crop is detrended on its own and loses its border


def test_recipe_paper_is_moving_average_51_then_the_centred_201_by_101_region(scan) -> None:
    z, pitch = scan
    res = heightmap.roughness(z, pitch, recipe="paper", keep_arrays=False)
    assert res.settings["recipe"] == "paper" and res.settings["detrend"] == "moving-average:51"
    assert res.settings["region"] == [25, 75, 201, 101] and res.n_valid == 201 * 101
    same = heightmap.roughness(z, pitch, detrend="moving-average:51", region=(25, 75, 201, 101), keep_arrays=False)
    assert res.R == same.R
    moved = heightmap.roughness(z, pitch, recipe="paper", region=(30, 30, 201, 101), keep_arrays=False)
    assert moved.settings["region"] == [30, 30, 201, 101] and moved.R != res.R


@pytest.mark.parametrize("kwargs, message", [
    (dict(recipe="paper", detrend="plane"), r"--recipe paper sets --detrend moving-average:51 .*do not pass"),
    (dict(recipe="iso"), r"--recipe 'iso' unknown; use one of paper"),
    (dict(region=(0, 0, 300, 10)), r"--region 0 0 300 10 does not fit the 251 x 251 map"),
    (dict(crop=(0, 0, 2, 10)), r"--crop 0 0 2 10 does not fit"),
    (dict(sdq_differences="backward"), r"--sdq-differences 'backward' unknown; use central or forward"),
])
def test_bad_recipe_region_or_sdq_names_the_flag(scan, kwargs: dict, message: str) -> None:
    z, pitch = scan
    with pytest.raises(UrushiInputError, match=message):
        heightmap.roughness(z, pitch, keep_arrays=False, **kwargs)


def test_recipe_paper_on_a_small_map_asks_for_a_region() -> None:
    surf = S.sinusoids((120, 240))
    with pytest.raises(UrushiInputError, match=r"too small for a centred 201 x 101 region .*give --region"):
        heightmap.roughness(surf.z, surf.pitch, recipe="paper")
    assert heightmap.roughness(surf.z, surf.pitch, recipe="paper", region=(30, 30, 150, 60)).n_valid == 150 * 60


def test_forward_sdq_is_surfalizes_formula_and_central_is_the_default() -> None:
    surf = S.with_laser(S.paper_like("acrylic", shape=(90, 110)), noise_sigma=50e-9, seed=4)
    res = {m: heightmap.roughness(surf.z, surf.pitch, detrend="none", sdq_differences=m, keep_arrays=False)
           for m in ("central", "forward")}
    d = surf.z - surf.z.mean()  # surfalize: sqrt((sum diff_x^2 + sum diff_y^2) / A), A = number of points
    dx, dy = np.diff(d, axis=1) / surf.pitch[0], np.diff(d, axis=0) / surf.pitch[1]
    assert res["forward"].Sdq == pytest.approx(np.sqrt((np.sum(dx ** 2) + np.sum(dy ** 2)) / d.size), rel=1e-12)
    assert res["forward"].settings["sdq_differences"] == "forward"
    # Noise at the pitch scale: forward differences see it fully, central ones half as much.
    assert res["forward"].Sdq > 1.2 * res["central"].Sdq
    assert res["forward"].R == res["central"].R  # R does not depend on the Sdq scheme


def test_cli_takes_region_recipe_and_sdq_differences(scan, tmp_path, capfd) -> None:
    z, pitch = scan
    path = tmp_path / "scan.npy"
    np.save(path, z * 1e6)
    base = ["roughness", str(path), "--height-unit", "um", "--pitch-um", "2", "--json"]
    assert main(base + ["--recipe", "paper", "--sdq-differences", "forward"]) == 0
    out = json.loads(capfd.readouterr().out)
    assert out["settings"]["region"] == [25, 75, 201, 101] and out["settings"]["sdq_differences"] == "forward"
    assert main(base + ["--recipe", "paper", "--detrend", "plane"]) == 2
    assert "urushi: error: --recipe paper sets --detrend" in capfd.readouterr().err
