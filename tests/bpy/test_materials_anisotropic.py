"""Anisotropic measured materials in real Blender (5.2 in .venv, 4.2 in .venv-42): node inputs, provenance,
and a Cycles flat-capture render whose anisotropic fit recovers m_u, m_v and the angle."""

from __future__ import annotations

import math

import numpy as np
import pytest

import bpy  # noqa: E402  (required: tests/bpy fail loudly without it)

from urushi.addon import materials, render, scenes  # noqa: E402
from urushi.core import fit  # noqa: E402
from urushi.core.optics import ggx_match  # noqa: E402
from urushi.core.util.errors import UrushiInputError  # noqa: E402

M_U, M_V, ANGLE = 0.03, 0.015, 30.0
DPP, D = 0.1, 1.16


def test_cook_torrance_glossy_gets_anisotropy_rotation_and_a_uv_tangent(empty_scene):
    mat = materials.build_material("A", M_U, m_v=M_V, anisotropy_angle_deg=ANGLE, base_color=(0, 0, 0))
    nodes = mat.node_tree.nodes
    glossy, tangent = nodes[materials.NODE_SPECULAR], nodes[materials.NODE_TANGENT]
    # Cycles' Glossy: α = r², α_x = α/(1 + A) along the tangent, α_y = α(1 + A).
    alpha = glossy.inputs["Roughness"].default_value ** 2
    aniso = glossy.inputs["Anisotropy"].default_value
    assert alpha / (1 + aniso) == pytest.approx(M_U, rel=1e-6) and alpha * (1 + aniso) == pytest.approx(M_V, rel=1e-6)
    assert glossy.inputs["Rotation"].default_value == pytest.approx(ANGLE / 360, rel=1e-6)
    assert tangent.direction_type == 'UV_MAP' and tangent.uv_map == ""
    assert glossy.inputs["Tangent"].links[0].from_node == tangent
    # The Principled export twin is anisotropic too, GGX-matched per axis, on the same tangent.
    twin = nodes[materials.NODE_TWIN]
    a_u, a_v = (ggx_match.ggx_alpha_for_beckmann(m)[0] for m in (M_U, M_V))
    a = twin.inputs["Roughness"].default_value ** 2
    aspect = math.sqrt(1 - 0.9 * twin.inputs["Anisotropic"].default_value)
    assert a / aspect == pytest.approx(a_u, rel=1e-5) and a * aspect == pytest.approx(a_v, rel=1e-5)
    assert twin.inputs["Tangent"].links[0].from_node == tangent
    prov = materials.material_provenance(mat)
    assert prov["m"] == M_U and prov["m_v"] == M_V and prov["anisotropy_angle_deg"] == ANGLE


def test_isotropic_material_has_no_tangent_and_rebuild_keeps_the_anisotropy(empty_scene):
    iso = materials.build_material("I", M_U)
    assert materials.NODE_TANGENT not in iso.node_tree.nodes and materials.material_provenance(iso)["m_v"] is None
    mat = materials.build_material("A", M_U, m_v=M_V, anisotropy_angle_deg=-40.0, tangent_uv_map="Scan")
    materials.rebuild(mat, builder="principled")
    bsdf = mat.node_tree.nodes[materials.NODE_PRINCIPLED]
    assert bsdf.inputs["Anisotropic"].default_value > 0.5
    assert bsdf.inputs["Anisotropic Rotation"].default_value == pytest.approx(320 / 360, rel=1e-6)
    assert mat.node_tree.nodes[materials.NODE_TANGENT].uv_map == "Scan"
    assert materials.material_provenance(mat)["m_v"] == M_V


def test_refuses_m_v_above_m_and_warns_past_the_principled_ratio(empty_scene):
    with pytest.raises(UrushiInputError, match="rougher axis"):
        materials.build_material("A", 0.01, m_v=0.02)
    mat = materials.build_material("P", 0.2, m_v=0.01, builder="principled")
    assert any("limit" in w for w in materials.material_provenance(mat)["warnings"])


def test_cycles_render_of_the_anisotropic_beckmann_material_is_recovered_by_the_fit(empty_scene):
    """The flat capture (96², 16 samples, point light) of the Cook–Torrance material, fitted with
    fit_flat(..., anisotropic=True): m_u, m_v within 1 % and the angle within 1°."""
    mat = materials.build_material("A", M_U, m_v=M_V, anisotropy_angle_deg=ANGLE, base_color=(0, 0, 0))
    scenes.build_flat_capture(bpy.context.scene, width=112, height=112, deg_per_px=DPP, distance_m=D,
                              material=mat, samples=16)
    img = render.render_to_array(bpy.context.scene)[..., :3].astype(np.float64)
    rgba = np.concatenate([img, np.ones(img.shape[:2] + (1,))], axis=-1).astype(np.float32)
    res = fit.fit_flat(rgba, DPP, distance_m=D, anisotropic=True).anisotropic
    print(f"anisotropic fit of the Cycles render: m_u = {res.m_u:.6g}, m_v = {res.m_v:.6g}, "
          f"angle = {res.angle_deg:.4f}° (truth {M_U}, {M_V}, {ANGLE}°)")
    assert res.m_u == pytest.approx(M_U, rel=0.01) and res.m_v == pytest.approx(M_V, rel=0.01)
    assert abs(res.angle_deg - ANGLE) < 1.0
    assert res.supported


def test_cli_material_builds_the_anisotropic_material(tmp_path, empty_scene):
    import json
    import subprocess
    import sys

    out = tmp_path / "brushed.blend"
    done = subprocess.run([sys.executable, "-m", "urushi", "material", "--m", str(M_U), "--m-v", str(M_V),
                           "--anisotropy-angle-deg", str(ANGLE), "-o", str(out), "--json"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    payload = json.loads(done.stdout)
    assert payload["m"] == M_U and payload["m_v"] == M_V and payload["anisotropy_angle_deg"] == ANGLE
    with bpy.data.libraries.load(str(out), link=False) as (data_from, data_to):
        data_to.materials = list(data_from.materials)
    glossy = data_to.materials[0].node_tree.nodes[materials.NODE_SPECULAR]
    assert glossy.inputs["Anisotropy"].default_value == pytest.approx(math.sqrt(M_V / M_U) - 1, rel=1e-6)
    bad = subprocess.run([sys.executable, "-m", "urushi", "material", "--R", "0.1", "--m-v", "0.01",
                          "-o", str(tmp_path / "x.blend")], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "--m-v needs --m" in bad.stderr and not (tmp_path / "x.blend").exists()


def _created(**kw) -> bpy.types.Material:
    """Run Create Measured Material; the one material it made."""
    before = set(bpy.data.materials)
    assert bpy.ops.urushi.create_material(**kw) == {'FINISHED'}
    (made,) = set(bpy.data.materials) - before
    return made


def test_create_material_operator_takes_m_v_and_the_angle(registered):
    props = bpy.context.scene.urushi.material
    props.source, props.m, props.builder = 'M', M_U, 'cook-torrance'
    mat = _created(m_v=M_V, anisotropy_angle=math.radians(ANGLE), tangent_uv_map="Scan")
    prov = materials.material_provenance(mat)
    assert prov["m_v"] == pytest.approx(M_V, rel=1e-6) and prov["anisotropy_angle_deg"] == pytest.approx(ANGLE, rel=1e-6)
    assert mat.node_tree.nodes[materials.NODE_TANGENT].uv_map == "Scan"
    with pytest.raises(RuntimeError, match="rougher axis"):  # m_v above m is refused, naming the fix
        bpy.ops.urushi.create_material(m_v=2 * M_U)
    assert materials.material_provenance(_created())["m_v"] is None  # each call starts isotropic (SKIP_SAVE)
