"""The demo's Blender step (quick): materials, sake-cup fit against its true m, renders, demo.blend."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import bpy  # noqa: E402  (required: tests/bpy fail loudly without it)


def test_blender_step_fits_the_sake_cup_and_saves_the_blend(empty_scene, tmp_path: Path) -> None:
    from urushi.addon import materials
    from urushi.addon.demo import blender_step
    from urushi.core import demo

    run = demo.run(tmp_path, quick=True, blender=blender_step)
    b = run.blender
    cup = b["cup"]
    # 128² px photo rendered with every light path at the true m, with the paper's camera (0.0246°/px):
    # the default method recovers m within 1 % (issue 21; at the paper's field of view on 128² px the
    # highlight was one pixel wide and every method, the render method too, gave +5.5 … +6 % ± 4.5 %).
    assert cup["m_fit"] == pytest.approx(cup["m_true"], rel=0.01), cup
    assert cup["m_stderr"] < 0.01 * cup["m_fit"]
    assert cup["fit"]["method"] in ("analytic", "interreflection") and cup["fit"]["method_reason"].startswith("auto")
    # R through eq. 13 inverted, with the demo's own calibration and with the paper's (exactly)
    assert cup["R_from_recovered"] == pytest.approx((cup["m_fit"] - run.calibration.c0) / run.calibration.c1, rel=1e-9)
    assert cup["R_from_paper"] == pytest.approx((cup["m_fit"] + 0.0023) / 0.0831, rel=1e-9)
    # Direct light only vs interreflection-aware, on the cup and the towel holder: both within 1 % here,
    # every render listed, the interreflection share reported.
    rows = b["concave"]
    assert [(r["object"], r["method"][:6]) for r in rows] == [
        ("sake cup", "direct"), ("sake cup", "interr"), ("towel holder (front)", "direct"),
        ("towel holder (front)", "interr")]
    for r in rows:
        assert abs(r["error"]) < 0.01 and r["renders"], r
        assert (r["interreflection share"] is None) == r["method"].startswith("direct"), r
    assert "Concave objects" in (tmp_path / "report.html").read_text(encoding="utf-8")
    assert [row["material"] for row in b["materials"]] == [f"Urushi {s.sample.name}" for s in run.samples]
    for row, s in zip(b["materials"], run.samples):
        assert row["m"] == pytest.approx(s.fit.m, rel=1e-9)
        assert row["Cycles roughness = √m"] == pytest.approx(s.fit.m ** 0.5, rel=1e-6)
    for key in ("photo_png", "profile_png", "photo_exr", "mesh", "spectrum"):
        assert (tmp_path / cup[key]).is_file(), key
    assert (tmp_path / b["renders"][0]["png"]).is_file()
    tex = b["textured"]  # the orange-peel lacquer from its maps (docs/maps.md)
    assert (tmp_path / tex["png"]).is_file() and (tmp_path / tex["maps"]).is_file()
    assert 0.0 < tex["rows"][0]["R_meso (normal map)"] < tex["rows"][0]["R_micro (R map)"]
    brushed = b["anisotropic"]  # the brushed lacquer's anisotropic material, rendered (addon/demo_anisotropic.py)
    assert (tmp_path / brushed["png"]).is_file()
    assert brushed["m_u"] == run.anisotropic["fit"]["m_u"] and brushed["m_v"] < brushed["m_u"]
    html = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert "fit-curved" in html and "plots/renders.png" in html and "plots/textured.png" in html
    assert "plots/brushed.png" in html
    assert json.loads((tmp_path / "results.json").read_text())["blender"]["cup"]["m_true"] == cup["m_true"]
    assert not list(tmp_path.glob(".*")), "temporary or backup files left behind"

    # demo.blend opens with the measured materials and the three scenes.
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "demo.blend"))
    names = set(bpy.data.materials.keys())
    assert {f"Urushi {s.sample.name}" for s in run.samples} <= names
    assert "Urushi sake cup (fit-curved)" in names and "Urushi orange peel (maps)" in names
    assert materials.material_provenance(bpy.data.materials[brushed["material"]])["m_v"] == pytest.approx(
        brushed["m_v"], rel=1e-6)
    assert set(b["scenes"]) <= set(bpy.data.scenes.keys()) and "Urushi Demo Towel Holder Capture" in b["scenes"]
    cup_scene = bpy.data.scenes["Urushi Demo Sake Cup Capture"]
    assert cup_scene.camera is not None and any(o.type == 'LIGHT' for o in cup_scene.objects)
