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

Anisotropic (``anisotropic=True``): anisotropy.exr (R_u, R_v, angle of u from +x in degrees) replaces
the m map. Per pixel m_axis is eq. 13 on each axis as :mod:`urushi.core.calibration.anisotropic`
applies the isotropic line, m_axis = c0 + c1·√2·R_axis (an isotropic pixel, R_u = R_v = R/√2, gets
m_u = m_v = m(R) exactly); for ``--m-from geometric`` :func:`~urushi.core.maps.encode.m_geometric` at √2·R_axis, as a
series (:func:`_axis_geometric`; relative error 1.5e-5 at R_axis = 0.1, 0.08 % at 0.2).
The coating adds in quadrature and m is floored at 1e-5, as the m map. Then α_axis = k·m_axis and
the BSDF's Roughness = (α_u α_v)^¼ with Anisotropy √(α_v/α_u) − 1 (Glossy) or (1 − α_v/α_u)/0.9
(Principled) and Rotation = angle/360 (:mod:`urushi.core.optics.anisotropic`), on a tangent along
the UV map's u. The anisotropy image is sampled Closest: linear filtering would average angles
across the ±90° wrap (89° and −89° are one axis, their mean 0° is the other).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import bpy

from ..core.calibration.library import Sample, sha256_file
from ..core.maps import files
from ..core.maps.encode import M_FLOOR
from ..core.optics.anisotropic import GLOSSY_ANISOTROPY_LIMIT
from ..core.optics.ggx_match import ggx_alpha_for_beckmann
from ..core.util.errors import UrushiInputError
from .material_nodes import link_uv_tangent

NODE_COORD = "Urushi Map Coordinates"
NODE_MAPPING = "Urushi Map Mapping"
NODE_NORMAL_IMAGE = "Urushi Normal Image"
NODE_M_IMAGE = "Urushi m Image"
NODE_NORMAL_MAP = "Urushi Normal Map"
NODE_ANISOTROPY_IMAGE = "Urushi Anisotropy Image"
NODE_ANISOTROPY_AXES = "Urushi Anisotropy R_u R_v Angle"
_SQRT2 = 2.0 ** 0.5
#: BSDF node → its (Anisotropy, Rotation) inputs: the Glossy BSDF's or the Principled BSDF's.
_ANISO_INPUTS = {False: ("Anisotropy", "Rotation"), True: ("Anisotropic", "Anisotropic Rotation")}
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


def _math(nt: bpy.types.ShaderNodeTree, op: str, a: Any, b: Any = None, c: Any = None,
          location: tuple[float, float] = (0.0, 0.0)):
    """A Math node ``op`` on sockets or numbers (None: input unused); its output socket."""
    node = nt.nodes.new("ShaderNodeMath")
    node.operation = op
    node.label = f"Urushi {op.lower()}"
    node.location = location
    for i, value in enumerate((a, b, c)):
        if value is None:
            continue
        if isinstance(value, (int, float)):
            node.inputs[i].default_value = float(value)
        else:
            nt.links.new(value, node.inputs[i])
    return node.outputs[0]


def _axis_line(nt: bpy.types.ShaderNodeTree, R_axis: Any, cal: dict[str, Any], y: float):
    """eq. 13 on one axis: m_axis = c0 + c1·√2·R_axis."""
    return _math(nt, 'MULTIPLY_ADD', R_axis, _SQRT2 * float(cal["c1"]), float(cal["c0"]), (-850, y))


def _axis_geometric(nt: bpy.types.ShaderNodeTree, R_axis: Any, cal: dict[str, Any], y: float):
    """The geometric m of one axis, m² = x(1 + 2x + 2x²) with x = 2R_axis²: E[sin²θ] = m² − 2m⁴ + 6m⁶ − … of
    :func:`urushi.core.maps.encode.beckmann_sin2` inverted to third order (relative error 1.5e-5 at R_axis = 0.1)."""
    x = _math(nt, 'MULTIPLY', _math(nt, 'MULTIPLY', R_axis, R_axis, location=(-1000, y)), 2.0, location=(-925, y))
    poly = _math(nt, 'MULTIPLY_ADD', _math(nt, 'MULTIPLY_ADD', x, 2.0, 2.0, (-850, y)), x, 1.0, (-775, y))
    return _math(nt, 'SQRT', _math(nt, 'MULTIPLY', poly, x, location=(-700, y + 40)), location=(-700, y))


#: maps.json's ``m_from`` → the nodes of m_axis from R_axis and the calibration (module docstring).
AXIS_M_FROM_R = {"calibration": _axis_line, "geometric": _axis_geometric}


def _axis_m(nt: bpy.types.ShaderNodeTree, R_axis: Any, method: str, cal: dict[str, Any], coat_m: float, y: float):
    """m_axis = max(√(max(m(R_axis), 0)² + coat²), 1e-5), clamped to 1 (module docstring; as
    :func:`urushi.core.maps.encode.m_map`: eq. 13 below zero adds nothing to the coat)."""
    m = AXIS_M_FROM_R[method](nt, R_axis, cal, y)
    if coat_m:
        m = _math(nt, 'MAXIMUM', m, 0.0, location=(-625, y))
        m = _math(nt, 'SQRT', _math(nt, 'MULTIPLY_ADD', m, m, coat_m * coat_m, (-550, y)), location=(-400, y))
    return _math(nt, 'MINIMUM', _math(nt, 'MAXIMUM', m, M_FLOOR, location=(-250, y)), 1.0, location=(-100, y))


def _anisotropic_inputs(nt: bpy.types.ShaderNodeTree, folder: Path, mapping: Any, desc: dict[str, Any]):
    """The anisotropy image → (m_u, m_v, Rotation) sockets, per pixel (module docstring)."""
    settings = desc.get("settings") or {}
    method = settings.get("m_from", "calibration")
    if method not in AXIS_M_FROM_R:
        raise UrushiInputError(f"{folder / files.JSON_NAME}: m_from {method!r} has no per-axis form; use one of "
                               f"{', '.join(AXIS_M_FROM_R)} (urushi maps --m-from)")
    cal = settings.get("calibration") or {}
    img = _image(nt, folder / files.FILES["anisotropy"][0], NODE_ANISOTROPY_IMAGE, (-1250, -950))
    img.interpolation = 'Closest'  # no averaging of angles across the ±90° wrap (module docstring)
    nt.links.new(mapping.outputs["Vector"], img.inputs["Vector"])
    axes = _node(nt, "ShaderNodeSeparateXYZ", NODE_ANISOTROPY_AXES, (-950, -950))
    nt.links.new(img.outputs["Color"], axes.inputs["Vector"])
    coat = float(settings.get("coat_m") or 0.0)
    m_u, m_v = (_axis_m(nt, axes.outputs[i], method, cal, coat, -950 - 150 * i) for i in (0, 1))
    rotation = _math(nt, 'FRACT', _math(nt, 'DIVIDE', axes.outputs[2], 360.0, location=(-700, -1250)),
                     location=(-550, -1250))
    return m_u, m_v, rotation


def _link_anisotropic(nt: bpy.types.ShaderNodeTree, bsdf: bpy.types.Node, ggx: bool, k: float, axes: tuple,
                      uv_map: str, y: float) -> None:
    """Roughness, Anisotropy and Rotation of ``bsdf`` from the per-pixel m_u, m_v and rotation."""
    m_u, m_v, rotation = axes
    ratio = _math(nt, 'DIVIDE', m_v, m_u, location=(50, y))  # α_v/α_u: k cancels
    alpha_uv = _math(nt, 'MULTIPLY', _math(nt, 'MULTIPLY', m_u, m_v, location=(50, y - 40)), k * k,
                     location=(200, y - 40))
    nt.links.new(_math(nt, 'POWER', alpha_uv, 0.25, location=(350, y - 40)), bsdf.inputs["Roughness"])
    if ggx:
        aniso = _math(nt, 'MINIMUM', _math(nt, 'MULTIPLY_ADD', ratio, -1.0 / 0.9, 1.0 / 0.9, (200, y)), 1.0,
                      location=(350, y))
    else:
        aniso = _math(nt, 'MAXIMUM', _math(nt, 'SUBTRACT', _math(nt, 'SQRT', ratio, location=(200, y)), 1.0,
                                           location=(350, y)), -GLOSSY_ANISOTROPY_LIMIT, location=(500, y))
    names = _ANISO_INPUTS[ggx]
    nt.links.new(aniso, bsdf.inputs[names[0]])
    nt.links.new(rotation, bsdf.inputs[names[1]])
    link_uv_tangent(nt, bsdf, uv_map)


def pack_images(material: bpy.types.Material) -> list[str]:
    """Pack the maps' images into the .blend (the material then travels without its maps folder, as an asset
    must); returns the names of the images packed."""
    packed = []
    for name in (NODE_NORMAL_IMAGE, NODE_M_IMAGE, NODE_ANISOTROPY_IMAGE):
        node = material.node_tree.nodes.get(name)
        if node is not None and node.image is not None and node.image.packed_file is None:
            node.image.pack()
            packed.append(node.image.name)
    return packed


def library_fields(folder: str | Path) -> dict[str, str]:
    """A library sample's maps fields for ``folder`` (checked as a maps folder): ``maps_dir`` (absolute) and
    ``maps_sha256`` (SHA-256 of its maps.json), e.g. ``make_sample("cup", R=0.25, **library_fields(DIR))``."""
    folder = Path(folder).resolve()
    files.read_description(folder)
    return {"maps_dir": str(folder), "maps_sha256": sha256_file(folder / files.JSON_NAME)}


def sample_maps(sample: Sample) -> str | None:
    """The maps folder of a library sample (None without one), refused when its maps.json changed since the
    sample recorded its hash (the maps would not be the ones measured)."""
    if not sample.maps_dir:
        return None
    folder = Path(sample.maps_dir)
    files.read_description(folder)
    if sample.maps_sha256 and sha256_file(folder / files.JSON_NAME) != sample.maps_sha256:
        raise UrushiInputError(f"sample {sample.name!r}: {folder / files.JSON_NAME} changed since the sample recorded "
                               "its maps_sha256; record the sample again with these maps, or restore them")
    return str(folder)


def apply(material: bpy.types.Material, folder: str | Path, uv_unit_m: float = 1.0, *, anisotropic: bool = False,
          tangent_uv_map: str = "") -> dict[str, Any]:
    """Put the maps of ``folder`` on a material made by ``build_material`` (module docstring).

    Parameters
    ----------
    material
        A Urushi material (its BSDF nodes are found by name).
    folder
        A folder written by ``urushi maps`` (``maps.json`` and the EXRs).
    uv_unit_m
        Metres one UV unit covers on the object (:func:`uv_unit_length_m`); 1 for a 1 m UV square.
    anisotropic, tangent_uv_map
        Per-pixel anisotropic roughness from anisotropy.exr (module docstring) on a tangent along the
        u of this UV map ("" = the active one; it should be the one the maps are mapped with).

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
    axes = _anisotropic_inputs(nt, folder, mapping, desc) if anisotropic else None
    for i, (name, ggx) in enumerate(_BSDFS.items()):
        bsdf = nt.nodes.get(name)
        if bsdf is None:
            continue
        nt.links.new(nmap.outputs["Normal"], bsdf.inputs["Normal"])
        k = k_ggx if ggx else 1.0
        if ggx is not None and axes is not None:
            _link_anisotropic(nt, bsdf, ggx, k, axes, tangent_uv_map, -950 - 300 * i)
        elif ggx is not None:
            nt.links.new(_roughness(nt, m_img.outputs["Color"], k, (-950, -600 - 150 * i)), bsdf.inputs["Roughness"])
    group = material["urushi"]
    group["maps"] = str(folder.resolve())
    group["maps_size_m"] = [float(size_x), float(size_y)]
    group["maps_uv_unit_m"] = float(uv_unit_m)
    group["maps_window_m"] = [float(v) for v in desc["separation"]["window_m"]]
    group["maps_anisotropic"] = bool(anisotropic)
    return desc
