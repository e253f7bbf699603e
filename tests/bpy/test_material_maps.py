"""Materials from texture maps (addon/material_maps.py, operators/material_from_maps.py; docs/maps.md) on
Blender 5.2 (.venv) and 4.2 (.venv-42): node tree, real size, and rendered flat-capture highlights."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import bpy  # noqa: E402  (required: tests/bpy fail loudly without it)

from urushi.addon import material_maps, materials, render, scenes  # noqa: E402
from urushi.core.maps import MapSet, files  # noqa: E402
from urushi.core.maps.encode import ROUGHNESS_INPUT  # noqa: E402
from urushi.core.synthetic.materials import flat_capture_image  # noqa: E402

W, DPP, D, M, IOR = 96, 0.0246, 1.16, 0.005, 1.5
SIZE = 0.5e-3  # the paper's 0.5 mm scan


def _folder(tmp: Path, normal=(0.0, 0.0, 1.0), m: float = M, n: int = 16) -> Path:
    """A maps folder of an n × n tile of SIZE with one normal and one m everywhere (a truth we know)."""
    nrm = np.broadcast_to(np.asarray(normal, float) / np.linalg.norm(normal), (n, n, 3)).copy()
    const = np.full((n, n), m)
    ms = MapSet(pitch_m=(SIZE / n, SIZE / n), shape=(n, n), size_m=(SIZE, SIZE), tileable="periodic",
                settings={"m_from": "geometric", "calibration": None}, separation={"window_m": [SIZE, SIZE], "R_micro": m, "R_meso": 0.0},
                statistics={"m": {"mean": m}, "m_floored_points": 0}, height=np.zeros((n, n)), normals=nrm,
                R=const, m=const, roughness=np.sqrt(const), anisotropy=np.zeros((n, n, 3)))
    tmp.mkdir(parents=True, exist_ok=True)
    files.write(ms, tmp)
    return tmp


def _render(material) -> np.ndarray:
    for obj in list(bpy.context.scene.collection.objects):
        bpy.data.objects.remove(obj)
    scene = bpy.context.scene
    cap = scenes.build_flat_capture(scene, width=W, height=W, deg_per_px=DPP, distance_m=D, samples=16)
    cap.plane.data.materials.append(material)
    return render.render_to_array(scene)[..., 1].astype(np.float64)


def _capture_uv_unit() -> float:
    """The flat capture plane's side: its UVs run 0 … 1 over it."""
    return 2.0 * 1.2 * D * math.hypot(W, W) * 0.5 * math.tan(math.radians(DPP))


def test_builders_agree_with_core_on_the_roughness_input() -> None:
    assert set(ROUGHNESS_INPUT) == set(materials.BUILDERS)


@pytest.mark.parametrize("builder", materials.BUILDERS)
def test_maps_node_tree_at_real_size(empty_scene, tmp_path, builder) -> None:
    folder = _folder(tmp_path / "maps")
    mat = materials.build_material("maps", M, builder=builder, maps=str(folder), maps_uv_unit_m=0.07)
    nodes = mat.node_tree.nodes
    assert tuple(nodes[material_maps.NODE_MAPPING].inputs["Scale"].default_value) == pytest.approx(
        (0.07 / SIZE, 0.07 / SIZE, 1.0))
    for name in (material_maps.NODE_NORMAL_IMAGE, material_maps.NODE_M_IMAGE):
        assert nodes[name].image.colorspace_settings.name == 'Non-Color'
    assert nodes[material_maps.NODE_NORMAL_MAP].space == 'TANGENT'
    glossy = materials.NODE_SPECULAR if builder == "cook-torrance" else materials.NODE_PRINCIPLED
    for bsdf in [glossy] + ([materials.NODE_TWIN] if builder == "cook-torrance" else []):
        assert nodes[bsdf].inputs["Normal"].links[0].from_node.name == material_maps.NODE_NORMAL_MAP
        assert nodes[bsdf].inputs["Roughness"].is_linked
    prov = materials.material_provenance(mat)
    assert prov["maps"] == str(folder.resolve()) and prov["maps_size_m"] == pytest.approx([SIZE, SIZE])
    materials.rebuild(mat, builder="principled")  # a rebuild keeps the maps
    assert mat.node_tree.nodes[materials.NODE_PRINCIPLED].inputs["Normal"].is_linked


def test_uv_unit_of_the_capture_plane(empty_scene) -> None:
    cap = scenes.build_flat_capture(bpy.context.scene, width=W, height=W, deg_per_px=DPP, distance_m=D)
    assert material_maps.uv_unit_length_m(cap.plane, bpy.context.scene) == pytest.approx(_capture_uv_unit(), rel=1e-6)
    bpy.context.scene.unit_settings.scale_length = 0.001  # a scene in millimetres
    assert material_maps.uv_unit_length_m(cap.plane, bpy.context.scene) == pytest.approx(
        1e-3 * _capture_uv_unit(), rel=1e-6)


@pytest.mark.parametrize("builder", materials.BUILDERS)
def test_flat_maps_render_the_measured_highlight(empty_scene, tmp_path, builder) -> None:
    """Flat maps of one m: Beckmann √m for Cook–Torrance, GGX √(k·m) for Principled, as without maps."""
    mat = materials.build_material("flat maps", M, builder=builder, ior=IOR, base_color=(0, 0, 0),
                                   maps=str(_folder(tmp_path)), maps_uv_unit_m=_capture_uv_unit())
    img = _render(mat)
    if builder == "principled":
        from urushi.core.optics.ggx_match import ggx_alpha_for_beckmann

        model = flat_capture_image(ggx_alpha_for_beckmann(M)[0], ior=IOR, width=W, height=W,
                                   distribution="ggx")[..., 1]
    else:
        model = flat_capture_image(M, ior=IOR, base_color=(0, 0, 0), width=W, height=W)[..., 1]
    row = W // 2
    rmse = float(np.sqrt(np.mean((img[row - 1:row + 1].mean(0) - model[row - 1:row + 1].mean(0)) ** 2)) / model.max())
    print(f"flat maps ({builder}): profile RMSE {100 * rmse:.3f} % of the peak (Blender {bpy.app.version_string})")
    assert rmse < 0.01


@pytest.mark.parametrize("normal, shift", [((1.0, 0.0, 0.0), (0, -1)), ((0.0, 1.0, 0.0), (1, 0))])
def test_normal_map_tilts_the_highlight_the_opengl_way(empty_scene, tmp_path, normal, shift) -> None:
    """A normal tilted by β towards +x (+y) faces the co-located camera from the point at −x (−y): the
    highlight moves by β / (0.0246° per px) towards image left (down)."""
    beta = math.radians(12 * DPP)
    n = np.array(normal) * math.sin(beta) + np.array([0.0, 0.0, math.cos(beta)])
    mat = materials.build_material("tilted", M, ior=IOR, base_color=(0, 0, 0), maps=str(_folder(tmp_path, n)),
                                   maps_uv_unit_m=_capture_uv_unit())
    img = _render(mat)
    rows, cols = np.indices(img.shape)
    w = np.where(img > 0.3 * img.max(), img, 0.0)
    centroid = np.array([(rows * w).sum(), (cols * w).sum()]) / w.sum() - (W - 1) / 2.0
    assert centroid == pytest.approx(12.0 * np.array(shift), abs=1.0)


def test_operator_material_from_maps(registered, tmp_path) -> None:
    folder = _folder(tmp_path / "maps")
    cap = scenes.build_flat_capture(bpy.context.scene, width=W, height=W, deg_per_px=DPP, distance_m=D)
    for obj in bpy.context.scene.objects:
        obj.select_set(obj == cap.plane)
    assert bpy.ops.urushi.material_from_maps(directory=str(folder), scale=2.0) == {'FINISHED'}
    mat = cap.plane.active_material
    scale = mat.node_tree.nodes[material_maps.NODE_MAPPING].inputs["Scale"].default_value
    assert scale[0] == pytest.approx(_capture_uv_unit() / (2.0 * SIZE), rel=1e-6)  # tiles of twice the scan
    nodes = mat.node_tree.nodes
    assert nodes[material_maps.NODE_NORMAL_IMAGE].image.packed_file is None  # linked to the folder by default


def test_packed_maps_travel_without_their_folder(registered, tmp_path) -> None:
    import shutil

    folder = _folder(tmp_path / "maps", normal=(0.2, 0.0, 1.0))
    cap = scenes.build_flat_capture(bpy.context.scene, width=W, height=W, deg_per_px=DPP, distance_m=D)
    for obj in bpy.context.scene.objects:
        obj.select_set(obj == cap.plane)
    assert bpy.ops.urushi.material_from_maps(directory=str(folder), pack=True) == {'FINISHED'}
    name = cap.plane.active_material.name
    blend = tmp_path / "packed.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
    shutil.rmtree(folder)
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    image = bpy.data.materials[name].node_tree.nodes[material_maps.NODE_NORMAL_IMAGE].image
    assert image.packed_file is not None and tuple(image.size) == (16, 16)
    pixel = np.array(image.pixels[:4])  # (0.2, 0, 1) normalized, encoded as (n + 1) / 2
    assert pixel[:3] == pytest.approx(0.5 * np.array([0.2, 0.0, 1.0]) / math.hypot(0.2, 1.0) + 0.5, abs=1e-3)


def test_operator_refuses_a_folder_without_maps(registered, tmp_path) -> None:
    before = len(bpy.data.materials)
    with pytest.raises(RuntimeError, match="not a folder; give the folder `urushi maps -o DIR` wrote"):
        bpy.ops.urushi.material_from_maps(directory=str(tmp_path / "nothing"))
    (tmp_path / "empty").mkdir()
    with pytest.raises(RuntimeError, match=r"empty: holds no maps\.json"):
        bpy.ops.urushi.material_from_maps(directory=str(tmp_path / "empty"))
    assert len(bpy.data.materials) == before  # a refused folder makes no material


def test_maps_repeat_at_the_scan_size_in_the_render(empty_scene, tmp_path) -> None:
    """A tile whose left half faces away from the camera (tilted 1°) shows as dark stripes in the highlight:
    their period in pixels is the tile's size over one pixel's footprint (real size through UV → Mapping)."""
    n, period_px = 16, 8
    footprint = D * math.tan(math.radians(DPP))
    tilt = math.radians(1.0)
    normals = np.zeros((n, n, 3))
    normals[..., 2] = 1.0
    normals[:, : n // 2] = (math.sin(tilt), 0.0, math.cos(tilt))
    size = period_px * footprint
    const = np.full((n, n), M)
    ms = MapSet(pitch_m=(size / n, size / n), shape=(n, n), size_m=(size, size), tileable="periodic",
                settings={"m_from": "geometric", "calibration": None},
                separation={"window_m": [size, size], "R_micro": M, "R_meso": 0.0},
                statistics={"m": {"mean": M}, "m_floored_points": 0}, height=np.zeros((n, n)), normals=normals,
                R=const, m=const, roughness=np.sqrt(const), anisotropy=np.zeros((n, n, 3)))
    files.write(ms, tmp_path)
    mat = materials.build_material("stripes", M, ior=IOR, base_color=(0, 0, 0), maps=str(tmp_path),
                                   maps_uv_unit_m=_capture_uv_unit())
    img = _render(mat)
    # the flat halves' highlight, ±20 px about the centre (the tilted halves light up 40 px to the left)
    row = img[W // 2 - 4:W // 2 + 4, W // 2 - 20:W // 2 + 20].mean(axis=0)
    dark = row < 0.05 * row.max()
    starts = np.flatnonzero(dark[1:] & ~dark[:-1]) + 1  # where each dark stripe begins
    assert len(starts) >= 4
    assert np.diff(starts) == pytest.approx(period_px, abs=0.5)  # one tile per 8 px: the scan's real size
