"""Texture maps on a measured material: the node tree of ``build_material(..., maps=DIR)`` (docs/maps.md).

The maps of ``urushi maps`` (a folder with ``maps.json``) go onto the tree that
:func:`urushi.addon.materials.build_material` made, by node name:

    Texture Coordinate (UV) → Mapping (Scale = uv_unit_m / size_m: one tile per scan size)
        ├→ Image Texture normal.exr (Non-Color) → Normal Map (tangent space, OpenGL +Y) → every BSDF's Normal
        └→ Image Texture m.exr (Non-Color) → √(k·m) (Math) → each glossy BSDF's Roughness

``uv_unit_m`` is the length one UV unit covers on the object, in metres (:func:`uv_unit_length_m`
measures it from the mesh and the scene's unit scale), so the scan appears at its real size
and its +x along the UV map's +u (the Normal Map node's tangent). k is 1 for the Beckmann
glossy (Cycles' α = r², α = m) and the GGX match of the map's mean m for Principled BSDFs (the
Principled builder and the export twin); k varies by < 0.1 % over the m of a map. The m map,
not the builder's roughness.exr, feeds the nodes so that both BSDFs of a Cook–Torrance tree get
their own exact input from one map.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import bpy

from ..core.maps import files
from ..core.optics.ggx_match import ggx_alpha_for_beckmann
from ..core.util.errors import UrushiInputError

NODE_COORD = "Urushi Map Coordinates"
NODE_MAPPING = "Urushi Map Mapping"
NODE_NORMAL_IMAGE = "Urushi Normal Image"
NODE_M_IMAGE = "Urushi m Image"
NODE_NORMAL_MAP = "Urushi Normal Map"
#: BSDF node name (addon.materials) → whether its Roughness is GGX-matched (Principled) or Beckmann.
_BSDFS = {"Urushi Specular": False, "Urushi Principled": True, "Urushi Export Twin": True, "Urushi Diffuse": None}


def uv_unit_length_m(obj: bpy.types.Object, scene: bpy.types.Scene) -> float:
    """Metres that one UV unit covers on ``obj``: √(surface area / UV area), in the scene's units.

    The object's scale counts (its world-space area); the scene's ``unit_settings.scale_length``
    converts Blender units to metres. Raises UrushiInputError for a mesh without UVs or faces.
    """
    mesh = obj.data
    if obj.type != 'MESH' or not mesh.uv_layers.active or not mesh.polygons:
        raise UrushiInputError(f"{obj.name}: the maps need a mesh with faces and a UV map (UV ▸ Unwrap)")
    uv = mesh.uv_layers.active.data
    world = obj.matrix_world.to_3x3()
    area = uv_area = 0.0
    for poly in mesh.polygons:
        loops = list(poly.loop_indices)
        p = [world @ mesh.vertices[mesh.loops[i].vertex_index].co for i in loops]
        t = [uv[i].uv for i in loops]
        for j in range(1, len(loops) - 1):  # fan triangles
            area += (p[j] - p[0]).cross(p[j + 1] - p[0]).length / 2.0
            uv_area += abs((t[j] - t[0]).cross(t[j + 1] - t[0])) / 2.0
    if not uv_area > 0.0:
        raise UrushiInputError(f"{obj.name}: its UV map has no area; unwrap it (UV ▸ Unwrap)")
    return (area / uv_area) ** 0.5 * scene.unit_settings.scale_length


def _node(nt: bpy.types.ShaderNodeTree, type_name: str, name: str, location: tuple[float, float]):
    node = nt.nodes.new(type_name)
    node.name = node.label = name
    node.location = location
    return node


def _image(nt: bpy.types.ShaderNodeTree, path: Path, name: str, location: tuple[float, float]):
    node = _node(nt, "ShaderNodeTexImage", name, location)
    node.image = bpy.data.images.load(str(path), check_existing=True)
    node.image.colorspace_settings.name = 'Non-Color'  # data, not colour: no view transform on it
    node.interpolation = 'Linear'
    node.extension = 'REPEAT'
    return node


def _roughness(nt: bpy.types.ShaderNodeTree, m_socket: Any, k: float, location: tuple[float, float]):
    scale = _node(nt, "ShaderNodeMath", f"Urushi k·m ({k:.4g})", location)
    scale.operation = 'MULTIPLY'
    scale.inputs[1].default_value = k
    nt.links.new(m_socket, scale.inputs[0])
    root = _node(nt, "ShaderNodeMath", f"Urushi √(k·m) ({k:.4g})", (location[0] + 180, location[1]))
    root.operation = 'SQRT'
    nt.links.new(scale.outputs[0], root.inputs[0])
    return root.outputs[0]


def pack_images(material: bpy.types.Material) -> list[str]:
    """Pack the maps' images into the .blend (the material then travels without its maps folder, as an asset
    must); returns the names of the images packed."""
    packed = []
    for name in (NODE_NORMAL_IMAGE, NODE_M_IMAGE):
        node = material.node_tree.nodes.get(name)
        if node is not None and node.image is not None and node.image.packed_file is None:
            node.image.pack()
            packed.append(node.image.name)
    return packed


def apply(material: bpy.types.Material, folder: str | Path, uv_unit_m: float = 1.0) -> dict[str, Any]:
    """Put the maps of ``folder`` on a material made by ``build_material`` (module docstring).

    Parameters
    ----------
    material
        A Urushi material (its BSDF nodes are found by name).
    folder
        A folder written by ``urushi maps`` (``maps.json`` and the EXRs).
    uv_unit_m
        Metres one UV unit covers on the object (:func:`uv_unit_length_m`); 1 for a 1 m UV square.

    Returns
    -------
    dict
        ``maps.json`` as read (the caller's provenance and reports use it).
    """
    folder = Path(folder)
    desc = files.read_description(folder)
    if not (uv_unit_m > 0.0):
        raise UrushiInputError(f"UV unit {uv_unit_m!r} m: give the positive length one UV unit covers")
    nt = material.node_tree
    size_x, size_y = desc["size_m"]
    coord = _node(nt, "ShaderNodeTexCoord", NODE_COORD, (-1700, -400))
    mapping = _node(nt, "ShaderNodeMapping", NODE_MAPPING, (-1500, -400))
    mapping.vector_type = 'POINT'
    mapping.inputs["Scale"].default_value = (uv_unit_m / size_x, uv_unit_m / size_y, 1.0)
    nt.links.new(coord.outputs["UV"], mapping.inputs["Vector"])
    normal_img = _image(nt, folder / files.FILES["normal"][0], NODE_NORMAL_IMAGE, (-1250, -250))
    m_img = _image(nt, folder / files.FILES["m"][0], NODE_M_IMAGE, (-1250, -600))
    for img in (normal_img, m_img):
        nt.links.new(mapping.outputs["Vector"], img.inputs["Vector"])
    nmap = _node(nt, "ShaderNodeNormalMap", NODE_NORMAL_MAP, (-950, -250))
    nmap.space = 'TANGENT'
    nt.links.new(normal_img.outputs["Color"], nmap.inputs["Color"])
    m_mean = float(desc["statistics"]["m"]["mean"])
    k_ggx = ggx_alpha_for_beckmann(m_mean)[0] / m_mean
    for i, (name, ggx) in enumerate(_BSDFS.items()):
        bsdf = nt.nodes.get(name)
        if bsdf is None:
            continue
        nt.links.new(nmap.outputs["Normal"], bsdf.inputs["Normal"])
        if ggx is not None:
            nt.links.new(_roughness(nt, m_img.outputs["Color"], k_ggx if ggx else 1.0, (-950, -600 - 150 * i)),
                         bsdf.inputs["Roughness"])
    group = material["urushi"]
    group["maps"] = str(folder.resolve())
    group["maps_size_m"] = [float(size_x), float(size_y)]
    group["maps_uv_unit_m"] = float(uv_unit_m)
    group["maps_window_m"] = [float(v) for v in desc["separation"]["window_m"]]
    return desc
