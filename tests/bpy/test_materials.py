"""Measured materials in real Blender (5.2 in .venv, 4.2 in .venv-42): node trees, provenance,
and rendered flat-capture highlights against the analytic model of eq. 14."""

from __future__ import annotations

import math

import numpy as np
import pytest

import bpy  # noqa: E402  (required: tests/bpy fail loudly without it)

from urushi.addon import materials, node_compat, render, scenes  # noqa: E402
from urushi.core import fit  # noqa: E402
from urushi.core.optics import ggx_match  # noqa: E402
from urushi.core.util.errors import UrushiInputError  # noqa: E402
from urushi.core.optics.microfacet import f0_from_ior  # noqa: E402
from urushi.core.synthetic.materials import flat_capture_image  # noqa: E402

W = 96            # renders stay tiny: 96 × 96, 16 samples, direct light only
DPP = 0.0246      # the paper's camera
D = 1.16          # the paper's distance
M = 0.005         # lobe 1/e half-width ≈ 12 px at 0.0246°/px
IOR = 1.5
BASE = (0.30, 0.05, 0.03)
IS_42 = node_compat.version() < (4, 3, 0)


def _render(material, *, deg_per_px=DPP, width=W):
    for obj in list(bpy.context.scene.collection.objects):
        bpy.data.objects.remove(obj)
    scene = bpy.context.scene
    scenes.build_flat_capture(scene, width=width, height=width, deg_per_px=deg_per_px, distance_m=D,
                              material=material, samples=16)
    return render.render_to_array(scene)[..., :3].astype(np.float64)


def _profile_rmse(img, model):
    """RMSE of the central profile (mean of the two rows straddling the centre), / model peak."""
    row = img.shape[0] // 2
    prof = 0.5 * (img[row - 1] + img[row])
    ref = 0.5 * (model[row - 1] + model[row])
    return float(np.sqrt(np.mean((prof - ref) ** 2)) / ref.max())


# ----------------------------------------------------------------------------- node trees

def test_cook_torrance_tree(empty_scene):
    mat = materials.build_material("CT", M, ior=IOR, base_color=BASE, specular_color=(1, 0.9, 0.8))
    nodes = mat.node_tree.nodes
    glossy = nodes[materials.NODE_SPECULAR]
    assert glossy.bl_idname == node_compat.glossy_node_type()
    assert glossy.distribution == 'BECKMANN'
    assert glossy.inputs["Roughness"].default_value == pytest.approx(math.sqrt(M), rel=1e-6)
    assert nodes[materials.NODE_FRESNEL].inputs["IOR"].default_value == pytest.approx(IOR)
    assert tuple(nodes[materials.NODE_TINT].inputs[1].default_value) == pytest.approx((1, 0.9, 0.8))
    assert tuple(nodes[materials.NODE_DIFFUSE].inputs["Color"].default_value)[:3] == pytest.approx(BASE)
    # Fresnel → tint → Glossy colour; Diffuse + Glossy → Add → Output.
    links = {(l.from_node.name, l.to_node.name) for l in mat.node_tree.links}
    assert links == {(materials.NODE_FRESNEL, materials.NODE_TINT), (materials.NODE_TINT, materials.NODE_SPECULAR),
                     (materials.NODE_DIFFUSE, materials.NODE_ADD), (materials.NODE_SPECULAR, materials.NODE_ADD),
                     (materials.NODE_ADD, materials.NODE_OUTPUT),
                     (materials.NODE_TWIN, materials.NODE_TWIN_OUTPUT)}   # the export twin (test_export.py)


def test_principled_tree(empty_scene):
    mat = materials.build_material("P", M, builder="principled", ior=1.45)
    bsdf = mat.node_tree.nodes[materials.NODE_PRINCIPLED]
    alpha, _ = ggx_match.ggx_alpha_for_beckmann(M)
    assert bsdf.distribution == 'GGX'
    assert bsdf.inputs["Roughness"].default_value == pytest.approx(math.sqrt(alpha), rel=1e-6)
    assert alpha / M == pytest.approx(1.20, abs=0.01)
    assert bsdf.inputs["IOR"].default_value == pytest.approx(1.45)
    assert bsdf.inputs["Specular IOR Level"].default_value == pytest.approx(0.5)
    assert mat.node_tree.nodes[materials.NODE_OUTPUT].inputs["Surface"].links[0].from_node == bsdf


def test_provenance_and_no_silent_overwrite(empty_scene):
    first = materials.build_material("Lacquer", 0.0193, provenance={"R": 0.256, "calibration": "paper",
                                                                    "source_files": ["a.exr", "b.csv"]})
    second = materials.build_material("Lacquer", 0.0193)
    assert first != second and second.name == "Lacquer.001"
    prov = materials.material_provenance(first)
    assert prov["m"] == pytest.approx(0.0193) and prov["R"] == pytest.approx(0.256)
    assert prov["builder"] == "cook-torrance" and prov["source_files"] == ["a.exr", "b.csv"]
    assert prov["F0"] == pytest.approx(float(f0_from_ior(1.5))) and prov["date"].startswith("20")
    assert materials.material_provenance(second)["R"] is None

    user = bpy.data.materials.new("User's own")
    with pytest.raises(UrushiInputError, match="not made by Urushi"):
        materials.build_material("x", 0.01, update_existing=user)

    rebuilt = materials.rebuild(first, builder="principled")
    assert rebuilt == first and rebuilt.name == "Lacquer"
    assert materials.NODE_PRINCIPLED in rebuilt.node_tree.nodes and materials.NODE_SPECULAR not in rebuilt.node_tree.nodes
    prov = materials.material_provenance(rebuilt)
    assert prov["builder"] == "principled" and prov["R"] == pytest.approx(0.256)  # kept on rebuild
    assert prov["source_files"] == ["a.exr", "b.csv"]


def test_input_warnings_are_stored_and_survive_a_rebuild(empty_scene):
    inputs = materials.resolve_inputs(R=0.01)   # the paper's eq. 13 gives m < 0: clamped to 1e-5
    assert any("clamped" in w for w in inputs.warnings)
    mat = materials.build_material(inputs.name, inputs.m, provenance=inputs.provenance())
    prov = materials.material_provenance(mat)
    assert prov["input_warnings"] == list(inputs.warnings)
    assert prov["warnings"][:len(inputs.warnings)] == list(inputs.warnings)
    assert any("float32" in w for w in prov["warnings"])     # α = 1e-5 is below Cycles' float32 limit
    materials.rebuild(mat, builder="principled")
    assert materials.material_provenance(mat)["input_warnings"] == list(inputs.warnings)


@pytest.mark.parametrize("m", [0.0, -1e-3, 2.0, float("nan")])
def test_bad_m_is_refused(empty_scene, m):
    with pytest.raises(UrushiInputError):
        materials.build_material("bad", m)


def test_warnings_follow_the_blender_version(empty_scene):
    near_cutoff = materials.roughness_mapping(6e-4, "cook-torrance")
    assert any("perfect mirror" in w for w in near_cutoff.warnings) == IS_42
    assert any("float32" in w for w in materials.roughness_mapping(3e-4).warnings)
    assert materials.roughness_mapping(0.0193).warnings == ()
    mat = materials.build_material("tiny", 3e-4)
    assert any("float32" in w for w in materials.material_provenance(mat)["warnings"])


# ----------------------------------------------------------------------------- renders

def test_point_light_intensity_convention(empty_scene):
    """A white Lambertian plane: L = (1/π) · I cos³φ / d² with I = P/(4π) = 1 W/sr."""
    white = bpy.data.materials.new("white")
    nt = node_compat.ensure_node_tree(white)
    nt.nodes["Principled BSDF"].inputs["Base Color"].default_value = (1, 1, 1, 1)
    nt.nodes["Principled BSDF"].inputs["Specular IOR Level"].default_value = 0.0
    nt.nodes["Principled BSDF"].inputs["Roughness"].default_value = 1.0
    img = _render(white, deg_per_px=0.5, width=32)
    model = flat_capture_image(1.0, ior=1.0 + 1e-9, base_color=(1, 1, 1), width=32, height=32,
                               deg_per_px=0.5, distance_m=D)
    assert np.median(img / model) == pytest.approx(1.0, abs=0.01)


def test_cook_torrance_highlight_matches_eq14(empty_scene):
    mat = materials.build_material("CT", M, ior=IOR, base_color=BASE)
    img = _render(mat)
    model = flat_capture_image(M, ior=IOR, base_color=BASE, width=W, height=W)
    rmse = _profile_rmse(img[..., 1], model[..., 1])
    print(f"cook-torrance m={M}: profile RMSE {100 * rmse:.3f} % of peak (Blender {bpy.app.version_string})")
    assert rmse < 0.005
    assert img[..., 1].max() / model[..., 1].max() == pytest.approx(1.0, abs=0.01)
    far = model[..., 1] < 1e-3 * model[..., 1].max()   # the diffuse term alone, as eq. 14 adds it
    assert np.median(img[far] / model[far]) == pytest.approx(1.0, abs=0.005)


def test_principled_highlight_matches_matched_ggx(empty_scene):
    mat = materials.build_material("P", M, builder="principled", ior=IOR, base_color=(0, 0, 0))
    img = _render(mat)
    alpha, shape_residual = ggx_match.ggx_alpha_for_beckmann(M)
    ggx = flat_capture_image(alpha, ior=IOR, width=W, height=W, distribution="ggx")
    beck = flat_capture_image(M, ior=IOR, width=W, height=W)
    rmse = _profile_rmse(img[..., 1], ggx[..., 1])
    norm = img[..., 1] / img[..., 1].max()
    vs_beckmann = _profile_rmse(norm, beck[..., 1] / beck[..., 1].max())
    print(f"principled: profile RMSE {100 * rmse:.3f} % vs GGX α={alpha:.4g}; shape vs Beckmann "
          f"{100 * vs_beckmann:.2f} % (core residual {100 * shape_residual:.2f} %)")
    assert rmse < 0.005
    assert vs_beckmann < 0.05


@pytest.mark.skipif(not node_compat.has_metallic_bsdf(),
                    reason="the Metallic BSDF (physical conductor) does not exist in Blender 4.2: "
                           "this is the alternative the Cook–Torrance builder was compared with on 4.3+")
def test_metallic_conductor_alternative_gives_the_same_highlight(empty_scene):
    """The measurement behind the builder choice: Metallic BSDF, physical conductor, k = 0."""
    mat = bpy.data.materials.new("metallic")
    nt = node_compat.ensure_node_tree(mat)
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    metal = nt.nodes.new("ShaderNodeBsdfMetallic")
    metal.distribution, metal.fresnel_type = 'BECKMANN', 'PHYSICAL_CONDUCTOR'
    metal.inputs["IOR"].default_value = (IOR, IOR, IOR)
    metal.inputs["Extinction"].default_value = (0.0, 0.0, 0.0)
    metal.inputs["Roughness"].default_value = math.sqrt(M)
    nt.links.new(metal.outputs[0], out.inputs["Surface"])
    metal_img = _render(mat)
    ct_img = _render(materials.build_material("CT", M, ior=IOR, base_color=(0, 0, 0)))
    model = flat_capture_image(M, ior=IOR, width=W, height=W)
    assert _profile_rmse(metal_img[..., 1], model[..., 1]) < 0.005
    assert _profile_rmse(ct_img[..., 1], metal_img[..., 1]) < 1e-3


def test_mirror_cutoff_warning_matches_the_render(empty_scene):
    """m = 6e-4 is under 4.2's mirror threshold: its highlight vanishes there, not on 5.2."""
    m = 6e-4
    mat = materials.build_material("near mirror", m, base_color=(0, 0, 0))
    warned = any("perfect mirror" in w for w in materials.material_provenance(mat)["warnings"])
    peak = _render(mat, width=32)[..., 1].max()
    expected = flat_capture_image(m, width=32, height=32)[..., 1].max()
    assert warned == IS_42
    assert (peak < 1e-3 * expected) == IS_42, (peak, expected)


def test_fit_flat_recovers_m_from_the_cook_torrance_render(empty_scene):
    mat = materials.build_material("CT", M, ior=IOR, base_color=(0, 0, 0))
    img = _render(mat)
    rgba = np.concatenate([img, np.ones(img.shape[:2] + (1,))], axis=-1).astype(np.float32)
    result = fit.fit_flat(rgba, DPP, distance_m=D)
    print(f"fit_flat on the Cook–Torrance render: m = {result.m:.6g} (truth {M})")
    # measured +0.034 % (5.2.3) and +0.037 % (4.2.23); Cycles is seeded, so 0.2 % leaves room for
    # other Cycles builds while a 1 % error of the fit or the material would fail
    assert result.m == pytest.approx(M, rel=2e-3)


def test_eevee_renders_the_principled_builder(empty_scene):
    mat = materials.build_material("P", 0.0193, builder="principled", base_color=BASE)
    scene = bpy.context.scene
    scenes.build_flat_capture(scene, width=32, height=32, deg_per_px=0.2, material=mat)
    scene.render.engine = node_compat.eevee_engine()
    scene.eevee.taa_render_samples = 1
    try:
        img = render.render_to_array(scene)
    except RuntimeError as exc:
        pytest.skip(f"EEVEE cannot render in this bpy background process (no GPU/OpenGL context): {exc}")
    assert img.shape == (32, 32, 4) and np.all(np.isfinite(img))
    centre = img[14:18, 14:18, 1].mean()
    assert centre > 5 * img[0, 0, 1] > 0  # a highlight at the centre over a lit diffuse plane


# ----------------------------------------------------------------------------- operators, CLI

def _cube(name="Cup"):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    return obj


def test_create_rebuild_and_preview_operators(registered):
    obj = _cube()
    props = bpy.context.scene.urushi.material
    props.source, props.R, props.builder = 'R', 0.256, 'cook-torrance'
    assert bpy.ops.urushi.create_material() == {'FINISHED'}
    mat = obj.active_material
    prov = materials.material_provenance(mat)
    assert prov["m"] == pytest.approx(-0.0023 + 0.0831 * 0.256, rel=1e-6)   # eq. 13 (R is a float32 property)
    assert prov["R"] == pytest.approx(0.256) and "eq. 13" in prov["calibration"]

    with bpy.context.temp_override(material=mat):
        assert bpy.ops.urushi.rebuild_material(builder='principled') == {'FINISHED'}
    assert obj.active_material == mat and materials.material_provenance(mat)["builder"] == "principled"

    assert bpy.ops.urushi.material_preview() == {'FINISHED'}
    image = props.preview_image
    px = np.empty(image.size[0] * image.size[1] * 4, dtype=np.float32)
    image.pixels.foreach_get(px)
    assert image.size[0] == 96 and px.reshape(-1, 4)[:, 1].max() > 0.0
    assert "Urushi Preview" not in bpy.data.scenes  # the temporary scene is gone

    props.source, props.sample = 'SAMPLE', "no such sample"
    with pytest.raises(RuntimeError, match="no sample named"):
        bpy.ops.urushi.create_material()


def test_cli_material_writes_a_blend(tmp_path, empty_scene):
    import json
    import subprocess
    import sys

    out = tmp_path / "sake.blend"
    done = subprocess.run([sys.executable, "-m", "urushi", "material", "--sample", "sake cup", "--builder",
                           "principled", "-o", str(out), "--json"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    payload = json.loads(done.stdout)
    assert payload["materials"] == ["Urushi sake cup"] and payload["m"] == pytest.approx(0.0189736, rel=1e-6)
    with bpy.data.libraries.load(str(out)) as (data_from, _):
        assert list(data_from.materials) == ["Urushi sake cup"]
    bad = subprocess.run([sys.executable, "-m", "urushi", "material", "--m", "3", "-o", str(tmp_path / "x.blend")],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "outside" in bad.stderr and not (tmp_path / "x.blend").exists()
