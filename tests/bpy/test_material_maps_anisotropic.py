"""Anisotropic materials from maps (addon/material_maps.py, ``build_material(maps=DIR, anisotropic=True)``) on
Blender 5.2 (.venv) and 4.2 (.venv-42): the per-pixel node inputs and a Cycles flat-capture render whose
anisotropic fit recovers the map's m_u, m_v and angle."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import bpy  # noqa: E402  (required: tests/bpy fail loudly without it)

from urushi.addon import material_maps, materials, render, scenes  # noqa: E402
from urushi.core import fit  # noqa: E402
from urushi.core.maps import MapSet, files  # noqa: E402
from urushi.core.maps.encode import m_geometric  # noqa: E402
from urushi.core.util.errors import UrushiInputError  # noqa: E402

M_U, M_V = 0.03, 0.015
DPP, D, W = 0.1, 1.16, 112
SIZE = 0.5e-3


def _folder(tmp: Path, angle_deg: float, settings: dict | None = None, n: int = 8,
            s: tuple[float, float] = (M_U, M_V)) -> Path:
    """A maps folder of one (R_u, R_v, angle) everywhere, R_axis = s_axis/√2 (geometric m_axis ≈ s_axis)."""
    aniso = np.broadcast_to([s[0] / math.sqrt(2), s[1] / math.sqrt(2), angle_deg], (n, n, 3)).copy()
    R = math.hypot(*s) / math.sqrt(2)
    const = np.full((n, n), R)
    normals = np.broadcast_to([0.0, 0.0, 1.0], (n, n, 3)).copy()
    ms = MapSet(pitch_m=(SIZE / n, SIZE / n), shape=(n, n), size_m=(SIZE, SIZE), tileable="periodic",
                settings=settings or {"m_from": "geometric", "calibration": None},
                separation={"window_m": [SIZE, SIZE], "R_micro": R, "R_meso": 0.0},
                statistics={"m": {"mean": R}, "m_floored_points": 0}, height=np.zeros((n, n)), normals=normals,
                R=const, m=const, roughness=np.sqrt(const), anisotropy=aniso)
    tmp.mkdir(parents=True, exist_ok=True)
    files.write(ms, tmp)
    return tmp


@pytest.mark.parametrize("builder, inputs", [("cook-torrance", ("Anisotropy", "Rotation")),
                                             ("principled", ("Anisotropic", "Anisotropic Rotation"))])
def test_anisotropy_map_drives_every_glossy_bsdf(empty_scene, tmp_path, builder, inputs) -> None:
    mat = materials.build_material("A", M_U, builder=builder, maps=str(_folder(tmp_path, 30.0)), anisotropic=True,
                                   tangent_uv_map="UVMap")
    nodes = mat.node_tree.nodes
    image = nodes[material_maps.NODE_ANISOTROPY_IMAGE]
    assert image.interpolation == 'Closest' and image.image.colorspace_settings.name == 'Non-Color'
    assert nodes[materials.NODE_TANGENT].uv_map == "UVMap"
    glossy = materials.NODE_SPECULAR if builder == "cook-torrance" else materials.NODE_PRINCIPLED
    bsdfs = [(glossy, inputs)] + ([(materials.NODE_TWIN, ("Anisotropic", "Anisotropic Rotation"))]
                                  if builder == "cook-torrance" else [])
    for name, (aniso, rotation) in bsdfs:
        bsdf = nodes[name]
        for socket in ("Roughness", aniso, rotation, "Tangent", "Normal"):
            assert bsdf.inputs[socket].is_linked, (name, socket)
        assert bsdf.inputs["Tangent"].links[0].from_node.name == materials.NODE_TANGENT
    assert materials.material_provenance(mat)["maps_anisotropic"] == 1
    materials.rebuild(mat, builder="principled")  # a rebuild keeps the anisotropic maps
    assert mat.node_tree.nodes[materials.NODE_PRINCIPLED].inputs["Anisotropic"].is_linked


def test_refusals(empty_scene, tmp_path) -> None:
    with pytest.raises(UrushiInputError, match="need a maps folder"):
        materials.build_material("A", M_U, anisotropic=True)
    folder = _folder(tmp_path, 0.0, {"m_from": "lookup", "calibration": None})
    with pytest.raises(UrushiInputError, match="no per-axis form"):
        materials.build_material("A", M_U, maps=str(folder), anisotropic=True)


def _render_fit(tmp_path: Path, angle: float, builder: str, settings: dict | None = None,
                s: tuple[float, float] = (M_U, M_V), dpp: float = DPP):
    """Flat capture (112², 16 samples, point light) of a uniform anisotropy map, fitted anisotropically."""
    cap = scenes.build_flat_capture(bpy.context.scene, width=W, height=W, deg_per_px=dpp, distance_m=D, samples=16)
    uv_unit = material_maps.uv_unit_length_m(cap.plane, bpy.context.scene)
    mat = materials.build_material("A", M_U, builder=builder, base_color=(0, 0, 0), maps=str(_folder(tmp_path, angle, settings, s=s)),
                                   maps_uv_unit_m=uv_unit, anisotropic=True)
    cap.plane.data.materials.append(mat)
    img = render.render_to_array(bpy.context.scene)[..., :3].astype(np.float64)
    rgba = np.concatenate([img, np.ones(img.shape[:2] + (1,))], axis=-1).astype(np.float32)
    res = fit.fit_flat(rgba, dpp, distance_m=D, anisotropic=True).anisotropic
    print(f"anisotropic maps, {builder}, Cycles {bpy.app.version_string}: m_u = {res.m_u:.6g}, m_v = {res.m_v:.6g}, "
          f"angle = {res.angle_deg:.4f}° (map: √2·R_u = {s[0]}, √2·R_v = {s[1]}, {angle}°, {settings or 'geometric'})")
    return res


def _angle_error(a: float, b: float) -> float:
    return abs((a - b + 90.0) % 180.0 - 90.0)


@pytest.mark.parametrize("angle", [30.0, -60.0])
def test_cycles_render_of_the_anisotropy_map_is_elongated_along_its_angle(empty_scene, tmp_path, angle) -> None:
    """Cook–Torrance: the map's m_u, m_v (geometric, m_geometric(√2·R_axis)) within 1 % and its angle within 1°
    (−60° goes through the Rotation's wrap to 300/360)."""
    res = _render_fit(tmp_path, angle, "cook-torrance")
    truth = m_geometric(np.array([M_U, M_V]))
    assert res.m_u == pytest.approx(truth[0], rel=0.01) and res.m_v == pytest.approx(truth[1], rel=0.01)
    assert _angle_error(res.angle_deg, angle) < 1.0
    assert res.supported


def test_principled_render_of_the_anisotropy_map_is_elongated_along_its_angle(empty_scene, tmp_path) -> None:
    """Principled (GGX matched per axis): a Beckmann fit of a GGX lobe is not exact in m, but the ellipse lies
    along the map's angle within 1° and keeps its axis ratio m_u/m_v = 2 within 2 % (measured 2.000)."""
    res = _render_fit(tmp_path, 30.0, "principled")
    assert _angle_error(res.angle_deg, 30.0) < 1.0
    assert res.m_u / res.m_v == pytest.approx(M_U / M_V, rel=0.02)


def test_operator_checkbox_builds_the_anisotropic_material(registered, tmp_path) -> None:
    cap = scenes.build_flat_capture(bpy.context.scene, width=32, height=32, deg_per_px=DPP, distance_m=D)
    for obj in bpy.context.scene.objects:
        obj.select_set(obj == cap.plane)
    assert bpy.ops.urushi.material_from_maps(directory=str(_folder(tmp_path, 10.0)), anisotropic=True,
                                             pack=True) == {'FINISHED'}
    nodes = cap.plane.active_material.node_tree.nodes
    assert nodes[materials.NODE_SPECULAR].inputs["Anisotropy"].is_linked
    assert nodes[material_maps.NODE_ANISOTROPY_IMAGE].image.packed_file is not None  # packed with the others


def test_calibrated_maps_render_eq13_per_axis_with_the_coat(empty_scene, tmp_path) -> None:
    """m_axis = √(max(c0 + c1·√2·R_axis, 0)² + coat²) per pixel, as core.maps.encode.m_map for the m map: with
    c0 = −0.05, c1 = 2.5 the u axis gets 0.025 ⊕ 0.01 and the v axis's line is below zero (−0.0125), leaving the
    coat alone; the render's fit finds both within 1 %."""
    settings = {"m_from": "calibration", "calibration": {"c0": -0.05, "c1": 2.5}, "coat_m": 0.01}
    res = _render_fit(tmp_path, 20.0, "cook-torrance", settings)
    assert res.m_u == pytest.approx(math.hypot(-0.05 + 2.5 * M_U, 0.01), rel=0.01)
    assert res.m_v == pytest.approx(0.01, rel=0.01)
    assert _angle_error(res.angle_deg, 20.0) < 1.0


def test_geometric_maps_render_the_geometric_m_of_each_axis(empty_scene, tmp_path) -> None:
    """--m-from geometric: m_axis = m_geometric(√2·R_axis) (core.maps.encode), whose third-order series the nodes
    evaluate; at √2·R = 0.1, 0.05 it is 1.0 %, 0.25 % above the small-slope √2·R_axis, which the fit resolves
    (measured −0.25 %, −0.08 %; asserted 0.5 %, which √2·R_axis alone would miss on u)."""
    res = _render_fit(tmp_path, 15.0, "cook-torrance", s=(0.1, 0.05), dpp=0.3)
    truth = m_geometric(np.array([0.1, 0.05]))
    print(f"geometric truth {truth}: fit/truth − 1 = {res.m_u / truth[0] - 1:+.5f}, {res.m_v / truth[1] - 1:+.5f}")
    assert res.m_u == pytest.approx(truth[0], rel=0.005) and res.m_v == pytest.approx(truth[1], rel=0.005)
    assert _angle_error(res.angle_deg, 15.0) < 1.0
