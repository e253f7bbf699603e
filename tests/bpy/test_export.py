"""Measured materials leave Blender intact: Blender's own glTF, USD and FBX exporters read the
Cook–Torrance material's Principled twin; the CLI writes a MaterialX document (5.2 and 4.2)."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import bpy  # noqa: E402  (required: tests/bpy fail loudly without it)

from urushi.addon import materials, render, scenes  # noqa: E402
from urushi.core.optics import ggx_match  # noqa: E402

M, IOR, BASE = 0.0193, 1.54, (0.444895, 0.0286088, 0.0420703)
GGX_ROUGHNESS = math.sqrt(ggx_match.ggx_alpha_for_beckmann(M)[0])


def _object_with(material):
    mesh = bpy.data.meshes.new("Plate")
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], [], [(0, 1, 2, 3)])
    obj = bpy.data.objects.new("Plate", mesh)
    bpy.context.scene.collection.objects.link(obj)
    mesh.materials.append(material)
    return obj


@pytest.fixture(params=materials.BUILDERS)
def exported(request, empty_scene):
    mat = materials.build_material("Sake", M, builder=request.param, ior=IOR, base_color=BASE)
    _object_with(mat)
    return mat


def test_cook_torrance_tree_has_an_export_twin_and_cycles_keeps_eq14(empty_scene):
    mat = materials.build_material("CT", M, ior=IOR, base_color=BASE)
    nodes = mat.node_tree.nodes
    twin, ct_out, twin_out = nodes[materials.NODE_TWIN], nodes[materials.NODE_OUTPUT], nodes[materials.NODE_TWIN_OUTPUT]
    assert (ct_out.target, twin_out.target, twin_out.is_active_output) == ('CYCLES', 'ALL', True)
    assert twin_out.inputs["Surface"].links[0].from_node == twin
    assert twin.inputs["Roughness"].default_value == pytest.approx(GGX_ROUGHNESS, rel=1e-6)
    assert twin.inputs["IOR"].default_value == pytest.approx(IOR)
    assert materials.material_provenance(mat)["export_roughness"] == pytest.approx(GGX_ROUGHNESS, rel=1e-6)
    # USD takes the first Principled/Diffuse node: the twin must come before the Diffuse BSDF.
    bsdfs = [n.name for n in nodes if n.bl_idname in ("ShaderNodeBsdfPrincipled", "ShaderNodeBsdfDiffuse")]
    assert bsdfs[0] == materials.NODE_TWIN
    # Cycles renders the Cook–Torrance output, not the twin: the flat-capture peak is Beckmann's.
    scenes.build_flat_capture(bpy.context.scene, width=33, height=33, deg_per_px=0.05, material=mat, samples=4)
    with_twin = render.render_to_array(bpy.context.scene)[16, 16, 0]
    twin_out.target = 'CYCLES'   # now Cycles must pick one of two CYCLES outputs: make the twin render
    ct_out.target = 'EEVEE'
    only_twin = render.render_to_array(bpy.context.scene)[16, 16, 0]
    # Beckmann peak / matched GGX peak = k² ≈ 1.44 (docs/materials.md, GGX matching).
    assert with_twin / only_twin == pytest.approx(1.44, rel=0.1)


def test_gltf_export_keeps_roughness_and_colour_not_ior(exported, tmp_path):
    out = tmp_path / "sake.gltf"
    assert bpy.ops.export_scene.gltf(filepath=str(out), export_format='GLTF_SEPARATE') == {'FINISHED'}
    (mat,) = json.loads(out.read_text())["materials"]
    pbr = mat["pbrMetallicRoughness"]
    assert pbr["roughnessFactor"] == pytest.approx(GGX_ROUGHNESS, rel=1e-6)
    assert pbr["baseColorFactor"][:3] == pytest.approx(BASE, rel=1e-6) and pbr.get("metallicFactor", 1) == 0
    # Blender writes KHR_materials_ior only beside transmission/volume/specular extensions, so
    # glTF readers take their default 1.5 (F0 0.040 instead of 0.045 here; docs/materials.md).
    assert "KHR_materials_ior" not in mat.get("extensions", {})


def test_usd_export_keeps_roughness_colour_and_ior(exported, tmp_path):
    out = tmp_path / "sake.usda"
    assert bpy.ops.wm.usd_export(filepath=str(out)) == {'FINISHED'}
    inputs = dict(re.findall(r"inputs:(\w+) = ([^\n]+)", out.read_text()))
    assert float(inputs["roughness"]) == pytest.approx(GGX_ROUGHNESS, rel=1e-5)
    assert float(inputs["ior"]) == pytest.approx(IOR, rel=1e-6)
    color = [float(v) for v in inputs["diffuseColor"].strip("()").split(",")]
    assert color == pytest.approx(BASE, rel=1e-5) and float(inputs["metallic"]) == 0.0


def test_fbx_round_trip_keeps_colour_and_roughness(exported, tmp_path):
    out = tmp_path / "sake.fbx"
    assert bpy.ops.export_scene.fbx(filepath=str(out)) == {'FINISHED'}
    before = set(bpy.data.materials)
    assert bpy.ops.import_scene.fbx(filepath=str(out)) == {'FINISHED'}
    (back,) = set(bpy.data.materials) - before
    bsdf = next(n for n in back.node_tree.nodes if n.bl_idname == "ShaderNodeBsdfPrincipled")
    assert tuple(bsdf.inputs["Base Color"].default_value)[:3] == pytest.approx(BASE, abs=1e-3)
    # The file stores a Phong shininess; Blender's importer inverts its own exporter's mapping.
    rough = bsdf.inputs["Roughness"].default_value
    print(f"FBX round trip: roughness {rough:.4f} for {GGX_ROUGHNESS:.4f}")
    assert rough == pytest.approx(GGX_ROUGHNESS, abs=1e-3)


def test_cli_material_writes_mtlx_with_warnings(tmp_path):
    blend, mtlx = tmp_path / "cup.blend", tmp_path / "cup.mtlx"
    done = subprocess.run([sys.executable, "-m", "urushi", "material", "--R", "0.01", "-o", str(blend),
                           "--mtlx", str(mtlx), "--mtlx-shader", "open_pbr_surface", "--json"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    payload = json.loads(done.stdout)
    assert payload["mtlx"] == str(mtlx) and any("clamped" in w for w in payload["warnings"])
    root = ET.parse(mtlx).getroot()
    surface = root.find("open_pbr_surface")
    values = {i.get("name"): i.get("value") for i in surface.iter("input")}
    assert float(values["specular_roughness"]) == pytest.approx(payload["export_roughness"], rel=1e-6)
    assert float(values["specular_ior"]) == pytest.approx(1.5)
    assert "clamped" in root.find("surfacematerial").get("doc")   # the warning travels with the file
    assert "urushi: warning:" in done.stderr and done.stderr.count("clamped") == 1   # said once, not twice

    bad = subprocess.run([sys.executable, "-m", "urushi", "material", "--m", "0.01", "-o", str(tmp_path / "x.blend"),
                          "--mtlx", str(tmp_path / "x.xml")], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "--mtlx" in bad.stderr and not (tmp_path / "x.blend").exists()
