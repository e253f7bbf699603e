"""The node graphs of the measured materials (docs/materials.md): one function per builder.

:mod:`urushi.addon.materials` picks the builder, maps m to the nodes' inputs
(:class:`~urushi.addon.materials.RoughnessMapping`) and stores the provenance; this module only
creates and links nodes. An anisotropic mapping (``rough.m_v`` set) adds the BSDF's
Anisotropy/Rotation and a Tangent node along the object's UV map u direction, which is the
scan's +x axis as mapped on the object.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import bpy

from . import node_compat

if TYPE_CHECKING:
    from .materials import RoughnessMapping

# Names of the nodes the builders create (tests and rebuilds find them by name).
NODE_DIFFUSE = "Urushi Diffuse"
NODE_SPECULAR = "Urushi Specular"
NODE_FRESNEL = "Urushi Fresnel"
NODE_TINT = "Urushi Specular Tint"
NODE_PRINCIPLED = "Urushi Principled"
NODE_ADD = "Urushi Add"
NODE_OUTPUT = "Urushi Output"
NODE_TWIN = "Urushi Export Twin"
NODE_TWIN_OUTPUT = "Urushi Export Output"
NODE_TANGENT = "Urushi Tangent"


def _anisotropy(nt: bpy.types.ShaderNodeTree, bsdf: bpy.types.Node, rough: "RoughnessMapping",
                inputs: tuple[str, str], uv_map: str) -> None:
    """Anisotropy and rotation inputs of ``bsdf`` and its tangent along the UV map's u (one shared Tangent node).

    Cycles rotates the tangent about the normal by Rotation × 2π, counter-clockwise seen from the
    normal: with the UV u along the scan's +x, u of the fit sits at its angle from +x.
    """
    if rough.m_v is None:
        return
    bsdf.inputs[inputs[0]].default_value = rough.anisotropy
    bsdf.inputs[inputs[1]].default_value = rough.rotation
    link_uv_tangent(nt, bsdf, uv_map)


def link_uv_tangent(nt: bpy.types.ShaderNodeTree, bsdf: bpy.types.Node, uv_map: str) -> bpy.types.Node:
    """Link ``bsdf``'s Tangent to the tree's one Tangent node along the UV map's u ("" = the active UV map)."""
    tangent = nt.nodes.get(NODE_TANGENT) or new_node(nt, "ShaderNodeTangent", NODE_TANGENT, (-700, 250))
    tangent.direction_type = 'UV_MAP'
    tangent.uv_map = uv_map
    nt.links.new(tangent.outputs["Tangent"], bsdf.inputs["Tangent"])
    return tangent


def new_node(nt: bpy.types.ShaderNodeTree, type_name: str, name: str, location: tuple[float, float]) -> bpy.types.Node:
    """A node of ``type_name`` named and labelled ``name`` at ``location``."""
    node = nt.nodes.new(type_name)
    node.name = node.label = name
    node.location = location
    return node


def build_cook_torrance(nt: bpy.types.ShaderNodeTree, rough: "RoughnessMapping", ior: float,
                        base: tuple[float, float, float], spec: tuple[float, float, float], uv_map: str = ""):
    """eq. 14: Add Shader(Diffuse BSDF, Beckmann Glossy BSDF × Fresnel(IOR) × specular colour); the Add's output."""
    diffuse = new_node(nt, "ShaderNodeBsdfDiffuse", NODE_DIFFUSE, (-300, 200))
    diffuse.inputs["Color"].default_value = (*base, 1.0)
    diffuse.inputs["Roughness"].default_value = 0.0  # Lambertian, eq. 14's first term
    fresnel = new_node(nt, "ShaderNodeFresnel", NODE_FRESNEL, (-700, -100))
    fresnel.inputs["IOR"].default_value = ior
    tint = new_node(nt, "ShaderNodeVectorMath", NODE_TINT, (-500, -100))
    tint.operation = 'MULTIPLY'
    tint.inputs[1].default_value = spec  # S_p(λ) of eq. 14 as RGB
    nt.links.new(node_compat.factor_output(fresnel), tint.inputs[0])
    glossy = new_node(nt, node_compat.glossy_node_type(), NODE_SPECULAR, (-300, -100))
    glossy.distribution = 'BECKMANN'
    glossy.inputs["Roughness"].default_value = rough.roughness
    _anisotropy(nt, glossy, rough, ("Anisotropy", "Rotation"), uv_map)
    nt.links.new(tint.outputs["Vector"], glossy.inputs["Color"])
    add = new_node(nt, "ShaderNodeAddShader", NODE_ADD, (0, 0))
    nt.links.new(diffuse.outputs["BSDF"], add.inputs[0])
    nt.links.new(glossy.outputs["BSDF"], add.inputs[1])
    return add.outputs[0]


def build_principled(nt: bpy.types.ShaderNodeTree, rough: "RoughnessMapping", ior: float,
                     base: tuple[float, float, float], spec: tuple[float, float, float], uv_map: str = "",
                     name: str = NODE_PRINCIPLED, location: tuple[float, float] = (-300, 0)):
    """Principled BSDF, GGX, roughness and anisotropy from ``rough``; its BSDF output."""
    bsdf = new_node(nt, "ShaderNodeBsdfPrincipled", name, location)
    bsdf.distribution = 'GGX'  # single scattering: equals multiscatter GGX at small α
    bsdf.inputs["Base Color"].default_value = (*base, 1.0)
    bsdf.inputs["Metallic"].default_value = 0.0
    bsdf.inputs["Roughness"].default_value = rough.roughness
    bsdf.inputs["IOR"].default_value = ior
    bsdf.inputs["Specular IOR Level"].default_value = 0.5  # exactly Fresnel(IOR)
    bsdf.inputs["Specular Tint"].default_value = (*spec, 1.0)
    _anisotropy(nt, bsdf, rough, ("Anisotropic", "Anisotropic Rotation"), uv_map)
    return bsdf.outputs["BSDF"]


def add_export_twin(nt: bpy.types.ShaderNodeTree, mapping, ior: float, base: tuple[float, float, float],
                    spec: tuple[float, float, float], uv_map: str = "") -> "RoughnessMapping":
    """The Principled (GGX-matched) twin of a Cook–Torrance tree, on its own active output (target All).

    ``mapping(builder)`` gives the twin's :class:`~urushi.addon.materials.RoughnessMapping`.

    Why: glTF, USD and FBX exporters only understand a Principled BSDF. The Cook–Torrance
    output is set to target Cycles, so Cycles still renders eq. 14; EEVEE and every exporter
    read the twin. It must be the tree's first BSDF node: Blender's USD exporter takes the
    first Principled or Diffuse BSDF it finds, whatever is linked (measured: the Diffuse BSDF
    first gives USD roughness 0).
    """
    twin = mapping("principled")
    bsdf = build_principled(nt, twin, ior, base, spec, uv_map, NODE_TWIN, (-300, 450))
    out = new_node(nt, "ShaderNodeOutputMaterial", NODE_TWIN_OUTPUT, (250, 450))
    out.target = 'ALL'
    nt.links.new(bsdf, out.inputs["Surface"])
    return twin
