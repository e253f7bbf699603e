"""Measured materials: Blender materials from a Beckmann roughness m (paper §6.1, eq. 14).

Two builders (``docs/materials.md`` has the node graphs and the measurements behind them):

``"cook-torrance"`` (Cycles)
    eq. 14 as nodes: Add Shader(Diffuse BSDF(base colour), Glossy BSDF(Beckmann,
    Roughness = √m, Color = Fresnel(IOR) × specular colour)). Cycles' Beckmann α is r², so
    α = m exactly. The Glossy BSDF has no Fresnel of its own; the Fresnel node supplies the
    exact dielectric F(n·v). Chosen by rendering the flat capture: on 5.2 this tree and a
    Metallic BSDF in physical-conductor mode with k = 0 give the same highlight (profile
    RMSE 0.13 % of the peak against the analytic model for both), the Metallic BSDF does not
    exist in 4.2, and a Mix Shader driven by the Fresnel factor darkens the diffuse term by
    1 − F (3 % measured), which eq. 14 does not have.
``"principled"`` (Cycles and EEVEE)
    Principled BSDF with GGX (Principled has no Beckmann): Roughness = √(k·m), k from
    :func:`urushi.core.optics.ggx_match.ggx_alpha_for_beckmann` (shape match, k ≈ 1.20),
    IOR as given, Specular IOR Level 0.5 (exact Fresnel of that IOR).

Anisotropic materials (``m_v``, ``anisotropy_angle_deg``; :func:`anisotropic_mapping`) set both
builders' Anisotropy/Rotation and a tangent along the object's UV u, the scan's +x
(docs/materials.md, "Anisotropic materials"); the node graphs are :mod:`.material_nodes`.

A Cook–Torrance material also carries a **Principled export twin** (GGX-matched, as the
Principled builder) on a second, active output of target All, while the eq. 14 tree's output
targets Cycles: Cycles renders eq. 14, and EEVEE and Blender's glTF/USD/FBX exporters read the
twin (tests/bpy/test_export.py; what survives each format is tabled in docs/materials.md).

Materials carry their provenance as a custom-property group ``material["urushi"]``
(:func:`material_provenance`): m, R, calibration, sample, source files, date, builder,
Blender version and the warnings that applied. :func:`build_material` never overwrites a
material it did not make: without ``update_existing`` it always creates a new material
(Blender appends ``.001`` to a taken name).
"""

from __future__ import annotations

import datetime
import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import bpy

from ..core.calibration.resolve import DEFAULT_BASE_COLOR, MaterialInputs, check_color, check_m, resolve_m
from ..core.version import __version__
from ..core.optics import anisotropic, ggx_match
from ..core.util.errors import UrushiInputError
from ..core.optics.microfacet import f0_from_ior
from ..core.optics.spectra import URUSHI_IOR
from . import material_nodes, node_compat
# The node names are part of this module's API (tests and rebuilds find the nodes by name).
from .material_nodes import (NODE_ADD, NODE_DIFFUSE, NODE_FRESNEL, NODE_OUTPUT, NODE_PRINCIPLED,  # noqa: F401
                             NODE_SPECULAR, NODE_TANGENT, NODE_TINT, NODE_TWIN, NODE_TWIN_OUTPUT)

#: Builder → (label, description): the one list behind every builder choice (panel, operators, CLI).
BUILDER_INFO: dict[str, tuple[str, str]] = {
    "cook-torrance": ("Cook–Torrance (Beckmann)",
                      "Eq. 14 in Cycles nodes: diffuse + Beckmann glossy with Fresnel, m as measured"),
    "principled": ("Principled (GGX-matched)",
                   "Principled BSDF with GGX roughness √(k·m), k ≈ 1.20; works in EEVEE and exporters"),
}
BUILDERS: tuple[str, ...] = tuple(BUILDER_INFO)

#: Keys of build_material's ``provenance`` argument → where the provenance stores them.
_EXTRA = {"R": "R", "calibration": "calibration", "sample": "sample", "source_files": "source_files",
          "warnings": "input_warnings"}

#: Key of the custom-property group that marks a material as made by Urushi.
PROVENANCE_KEY = "urushi"

#: Below this α, Cycles' float32 evaluation of the lobe is visibly wrong (5 % of the peak at
#: 1e-3, 43 % at 3e-4; docs/materials.md).
FLOAT32_ALPHA_LIMIT = 5e-4

@dataclass(frozen=True)
class RoughnessMapping:
    """How a Beckmann m becomes a node's roughness input for one builder."""

    builder: str
    m: float
    alpha: float            #: the distribution's α (Beckmann: m; GGX: k·m)
    roughness: float        #: the node's Roughness input, √α (Cycles squares it)
    ggx_k: float | None     #: k of α_GGX = k·m (principled only)
    ggx_residual: float | None  #: shape residual of the GGX match, fraction of the peak
    warnings: tuple[str, ...] = field(default=())
    # Anisotropic (``m`` is then m_u, ``alpha`` α_u and ``roughness`` the node's √√(α_u α_v)):
    m_v: float | None = None    #: Beckmann m along v (≤ m); None: isotropic
    alpha_v: float | None = None
    anisotropy: float = 0.0     #: the BSDF's Anisotropy (Glossy) or Anisotropic (Principled) input
    rotation: float = 0.0       #: its Rotation input, fraction of a turn (u's angle from the UV u axis)
    angle_deg: float = 0.0      #: u's angle from the scan's +x (UV u) axis, degrees


def roughness_mapping(m: float, builder: str = "cook-torrance",
                      blender_version: tuple[int, int, int] | None = None) -> RoughnessMapping:
    """Roughness input and the warnings that apply to ``m`` for ``builder`` on this Blender.

    Warnings: Blender 4.2 renders α ≤ √5e-7 ≈ 7.07e-4 as a perfect mirror (no highlight from
    a point light; fixed in 4.3); Cycles evaluates the lobe in float32, which distorts
    α < 5e-4; a GGX α above 1 is clamped by Cycles.
    """
    if builder not in BUILDERS:
        raise UrushiInputError(f"builder {builder!r} is unknown; use one of {', '.join(BUILDERS)}")
    m = check_m(m)
    version = tuple(blender_version or node_compat.version())
    k = residual = None
    if builder == "principled":
        alpha, residual = ggx_match.ggx_alpha_for_beckmann(m)
        k = alpha / m
    else:
        alpha = m
    warnings = []
    if version < (4, 3, 0) and alpha * alpha <= node_compat.MIRROR_THRESHOLD_ALPHA_SQ_42:
        warnings.append(f"Blender {'.'.join(map(str, version[:2]))} renders α = {alpha:.3g} "
                        f"(≤ {math.sqrt(node_compat.MIRROR_THRESHOLD_ALPHA_SQ_42):.3g}) as a perfect mirror: "
                        "a point light's highlight disappears; use Blender 4.3 or later")
    if alpha < FLOAT32_ALPHA_LIMIT:
        warnings.append(f"α = {alpha:.3g} < {FLOAT32_ALPHA_LIMIT:g}: Cycles evaluates the lobe in float32 "
                        "and distorts it (43 % of the peak at 3e-4); the rendered highlight is not reliable")
    if alpha > 1.0:
        warnings.append(f"GGX α = {alpha:.3g} > 1 is clamped to 1 by Cycles")
        alpha = 1.0
    return RoughnessMapping(builder, m, alpha, math.sqrt(alpha), k, residual, tuple(warnings))


def anisotropic_mapping(m_u: float, m_v: float, angle_deg: float = 0.0, builder: str = "cook-torrance",
                        blender_version: tuple[int, int, int] | None = None) -> RoughnessMapping:
    """Roughness, Anisotropy and Rotation inputs for Beckmann m_u ≥ m_v with u at ``angle_deg`` from the scan's +x.

    Cook–Torrance: the Glossy BSDF's Beckmann α_u = m_u, α_v = m_v exactly
    (:func:`urushi.core.optics.anisotropic.glossy_anisotropy`); Principled: each axis GGX-matched
    (α = k·m, :func:`~urushi.core.optics.ggx_match.ggx_alpha_for_beckmann`) and
    :func:`~urushi.core.optics.anisotropic.principled_anisotropy` (axis ratio at most 10, warned).
    The warnings are those of the sharper axis (m_v).
    """
    u = roughness_mapping(m_u, builder, blender_version)
    v = roughness_mapping(m_v, builder, blender_version)
    if not v.m <= u.m:
        raise UrushiInputError(f"m_v = {m_v:g} > m = {m_u:g}: m is the rougher axis m_u (≥ m_v); swap them and add "
                               "90° to the angle")
    angle = float(angle_deg)
    if not math.isfinite(angle):
        raise UrushiInputError(f"anisotropy angle {angle_deg!r}: give the angle of u from the scan's +x in degrees")
    warnings = list(v.warnings)
    if builder == "principled":
        roughness, aniso = anisotropic.principled_anisotropy(u.alpha, v.alpha)
        if u.alpha > anisotropic.PRINCIPLED_RATIO_LIMIT * v.alpha:
            warnings.append(f"GGX α_u/α_v = {u.alpha / v.alpha:.3g} exceeds the Principled BSDF's limit "
                            f"{anisotropic.PRINCIPLED_RATIO_LIMIT:g}: rendered with ratio 10 (same α_u·α_v); use "
                            "the cook-torrance builder")
    else:
        roughness, aniso = anisotropic.glossy_anisotropy(u.alpha, v.alpha)
    return RoughnessMapping(builder, u.m, u.alpha, roughness, u.ggx_k, u.ggx_residual, tuple(warnings), m_v=v.m,
                            alpha_v=v.alpha, anisotropy=aniso, rotation=anisotropic.cycles_rotation(angle),
                            angle_deg=angle)


def is_urushi_material(material: bpy.types.Material | None) -> bool:
    """Whether ``material`` was made by :func:`build_material` (carries Urushi's provenance)."""
    return material is not None and PROVENANCE_KEY in material.keys()


def material_provenance(material: bpy.types.Material) -> dict[str, Any]:
    """The provenance stored on a Urushi material (empty dict for other materials).

    Keys: ``made_by``, ``builder``, ``m``, ``R`` (or None), ``calibration``, ``sample``,
    ``source_files`` (list), ``date`` (UTC ISO 8601), ``ior``, ``F0``, ``alpha``,
    ``roughness_input``, ``export_roughness`` (the Principled roughness exporters read),
    ``ggx_k``, ``ggx_residual``, ``m_v`` (None when isotropic), ``anisotropy_angle_deg``,
    ``anisotropy_input``, ``tangent_uv_map``, ``base_color``, ``specular_color``, ``blender``,
    ``input_warnings`` (list: how m was obtained, e.g. eq. 13 clamped or extrapolated) and
    ``warnings`` (list: those plus the rendering limits of this Blender).
    """
    if not is_urushi_material(material):
        return {}
    group = material[PROVENANCE_KEY]
    raw = group.to_dict() if hasattr(group, "to_dict") else dict(group)
    out: dict[str, Any] = {}
    for key, value in raw.items():
        if hasattr(value, "to_list"):
            value = value.to_list()
        elif isinstance(value, (list, tuple)):
            value = list(value)
        out[key] = value
    for key in ("source_files", "input_warnings", "warnings"):
        out[key] = [s for s in str(out.get(key, "")).split("\n") if s]
    for key in ("R", "ggx_k", "ggx_residual", "m_v"):
        if key in out and isinstance(out[key], float) and math.isnan(out[key]):
            out[key] = None
    return out


def build_material(name: str, m: float, *, builder: str = "cook-torrance", ior: float = URUSHI_IOR,
                   base_color: Sequence[float] = DEFAULT_BASE_COLOR,
                   specular_color: Sequence[float] = (1.0, 1.0, 1.0),
                   provenance: Mapping[str, Any] | None = None,
                   update_existing: bpy.types.Material | None = None,
                   maps: str | None = None, maps_uv_unit_m: float = 1.0, m_v: float | None = None,
                   anisotropy_angle_deg: float = 0.0, tangent_uv_map: str = "",
                   anisotropic: bool = False) -> bpy.types.Material:
    """Build a measured material from Beckmann roughness ``m``.

    Parameters
    ----------
    name
        Name of a new material (Blender makes it unique). Ignored with ``update_existing``.
    m
        Beckmann roughness (RMS slope, eq. 10), 1e-5 … 1; with ``m_v``, the rougher axis m_u.
    builder
        ``"cook-torrance"`` (Cycles, Beckmann, eq. 14) or ``"principled"`` (GGX-matched,
        Cycles and EEVEE); see the module docstring.
    ior
        Refractive index of the lacquer (default :data:`urushi.core.optics.spectra.URUSHI_IOR`).
    base_color
        Diffuse colour S_d, scene-linear Rec.709 (e.g. from
        :func:`urushi.core.optics.spectra.reflectance_to_rgb`).
    specular_color
        Specular colour S_p (the paper uses 1).
    provenance
        Extra provenance: ``R``, ``calibration``, ``sample``, ``source_files`` (list of paths),
        ``warnings`` (list: problems in obtaining m, kept with the material and on rebuilds).
    update_existing
        A material made by Urushi to rebuild in place (its name is kept). A material that
        Urushi did not make is refused: Urushi never overwrites a user's material.
    maps, maps_uv_unit_m
        A folder of ``urushi maps`` and the metres one UV unit covers on the object: normal
        and m maps at the scan's real size (:func:`urushi.addon.material_maps.apply`).
    anisotropic
        With ``maps``: per-pixel anisotropic roughness from the folder's anisotropy.exr (R_u, R_v,
        angle; eq. 13 per axis), replacing the m map and any scalar ``m_v``.
    m_v, anisotropy_angle_deg, tangent_uv_map
        Anisotropic material: Beckmann m along v (≤ m), the angle of u from the scan's +x axis in
        degrees (``fit-flat --anisotropic``'s ``angle_deg`` or ``roughness``'s
        ``anisotropy_angle_deg``), and the UV map whose u direction is the scan's +x on the object
        ("" = the active one). See :func:`anisotropic_mapping`.

    Returns
    -------
    bpy.types.Material
        The material; ``material_provenance(mat)["warnings"]`` lists the warnings that
        apply (Blender 4.2 mirror cutoff, Cycles float32 limit).
    """
    def mapping(kind: str) -> RoughnessMapping:
        if m_v is None:
            return roughness_mapping(m, kind)
        return anisotropic_mapping(m, m_v, anisotropy_angle_deg, kind)

    if anisotropic and not maps:
        raise UrushiInputError("anisotropic maps need a maps folder (maps=DIR, urushi maps -o DIR)")
    rough = mapping(builder)
    ior, base, spec, extra = _checked(ior, base_color, specular_color, provenance)
    material = _target_material(name, update_existing, extra)
    nt = node_compat.ensure_node_tree(material)
    nt.nodes.clear()
    uv_map = str(tangent_uv_map or "")
    if builder == "cook-torrance":
        export = material_nodes.add_export_twin(nt, mapping, ior, base, spec, uv_map)
        surface = material_nodes.build_cook_torrance(nt, rough, ior, base, spec, uv_map)
    else:
        export, surface = rough, material_nodes.build_principled(nt, rough, ior, base, spec, uv_map)
    output = material_nodes.new_node(nt, "ShaderNodeOutputMaterial", NODE_OUTPUT, (250, 0))
    nt.links.new(surface, output.inputs["Surface"])
    if builder == "cook-torrance":
        output.target = 'CYCLES'
        nt.nodes[NODE_TWIN_OUTPUT].is_active_output = True
    material.diffuse_color = (*base, 1.0)     # viewport solid mode
    material.roughness = rough.roughness
    material.metallic = 0.0
    material[PROVENANCE_KEY] = _provenance(rough, export, builder, ior, base, spec, extra, uv_map)
    if maps:
        from . import material_maps

        material_maps.apply(material, maps, maps_uv_unit_m, anisotropic=anisotropic, tangent_uv_map=uv_map)
    return material


def _checked(ior: float, base_color: Sequence[float], specular_color: Sequence[float],
             provenance: Mapping[str, Any] | None) -> tuple[float, tuple, tuple, dict[str, Any]]:
    """The IOR, the two colours and the extra provenance, checked (bad input → UrushiInputError)."""
    ior = float(ior)
    if not (math.isfinite(ior) and 1.0 < ior <= 3.0):
        raise UrushiInputError(f"IOR = {ior:g}: a dielectric lacquer needs 1 < IOR <= 3 (urushi ≈ {URUSHI_IOR})")
    extra = dict(provenance or {})
    unknown = set(extra) - set(_EXTRA)
    if unknown:
        raise ValueError(f"unknown provenance keys {sorted(unknown)}; use {', '.join(_EXTRA)}")
    return ior, check_color("base colour", base_color), check_color("specular colour", specular_color), extra


def _target_material(name: str, update_existing: bpy.types.Material | None, extra: dict[str, Any]) -> bpy.types.Material:
    """A new material, or ``update_existing`` (Urushi's own only) with its stored provenance filling ``extra``."""
    if update_existing is None:
        return bpy.data.materials.new(name)
    if not is_urushi_material(update_existing):
        raise UrushiInputError(f"material {update_existing.name!r} was not made by Urushi; "
                               "Urushi only updates its own materials: create a new one instead")
    previous = material_provenance(update_existing)
    for key, stored in _EXTRA.items():
        extra.setdefault(key, previous.get(stored))
    return update_existing


def _provenance(rough: RoughnessMapping, export: RoughnessMapping, builder: str, ior: float,
                base: tuple[float, float, float], spec: tuple[float, float, float], extra: Mapping[str, Any],
                uv_map: str) -> dict[str, Any]:
    """The custom-property group ``material["urushi"]`` (keys: :func:`material_provenance`)."""
    R = extra.get("R")
    input_warnings = [str(w) for w in (extra.get("warnings") or [])]
    nan = float("nan")
    return {
        "made_by": f"Urushi {__version__}",
        "builder": builder,
        "m": rough.m,
        "R": nan if R is None else float(R),
        "calibration": str(extra.get("calibration") or ""),
        "sample": str(extra.get("sample") or ""),
        "source_files": "\n".join(str(p) for p in (extra.get("source_files") or [])),
        "date": datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat(),
        "ior": ior,
        "F0": float(f0_from_ior(ior)),
        "alpha": rough.alpha,
        "roughness_input": rough.roughness,
        "export_roughness": export.roughness,
        "ggx_k": nan if rough.ggx_k is None else rough.ggx_k,
        "ggx_residual": nan if rough.ggx_residual is None else rough.ggx_residual,
        "m_v": nan if rough.m_v is None else rough.m_v,
        "anisotropy_angle_deg": rough.angle_deg,
        "anisotropy_input": rough.anisotropy,
        "tangent_uv_map": uv_map,
        "base_color": list(base),
        "specular_color": list(spec),
        "blender": bpy.app.version_string,
        "input_warnings": "\n".join(input_warnings),
        "warnings": "\n".join([*input_warnings, *rough.warnings]),
    }


def rebuild(material: bpy.types.Material, *, builder: str | None = None) -> bpy.types.Material:
    """Rebuild a Urushi material from its own provenance, optionally with another builder."""
    prov = material_provenance(material)
    if not prov:
        raise UrushiInputError(f"material {material.name!r} was not made by Urushi; nothing to rebuild")
    return build_material(material.name, prov["m"], builder=builder or prov["builder"], ior=prov["ior"],
                          base_color=prov["base_color"], specular_color=prov["specular_color"],
                          update_existing=material, maps=prov.get("maps") or None,
                          maps_uv_unit_m=prov.get("maps_uv_unit_m", 1.0), m_v=prov.get("m_v"),
                          anisotropy_angle_deg=prov.get("anisotropy_angle_deg", 0.0),
                          tangent_uv_map=prov.get("tangent_uv_map", ""),
                          anisotropic=bool(prov.get("maps_anisotropic", False)))


def assign(material: bpy.types.Material, objects: Sequence[bpy.types.Object]) -> list[str]:
    """Put ``material`` in the active slot of each mesh-like object; return their names."""
    done = []
    for obj in objects:
        if obj.type not in {'MESH', 'CURVE', 'SURFACE', 'META', 'FONT'}:
            continue
        if len(obj.material_slots) == 0:
            obj.data.materials.append(material)
        else:
            obj.material_slots[obj.active_material_index].material = material
        done.append(obj.name)
    return done


def resolve_inputs(*, m: float | None = None, R: float | None = None, sample: str | None = None,
                   library_path: str | None = None, calibration_path: str | None = None,
                   scene: bpy.types.Scene | None = None, **colour: Any) -> MaterialInputs:
    """:func:`urushi.core.calibration.resolve.resolve_m` with the library and calibration from files,
    or, where a path is empty and ``scene`` is given, the scene's own.

    Parameters
    ----------
    library_path, calibration_path
        Sample library (JSON/CSV) and calibration (JSON, or a library to calibrate from, as
        ``urushi predict --calibration``). Empty: the scene's library (when it has samples) and
        the scene's calibration (:func:`urushi.addon.library.calibration_from_scene`); without a
        scene, the paper's presets and eq. 13.
    scene
        The Blender scene whose library and calibration are the defaults (None in the CLI).
    colour
        ``ior``, ``spectrum_path``, ``illuminant``, ``base_color`` of :func:`resolve_m`.
    """
    from ..core.calibration import library as core_library
    from ..core.calibration.load import load_calibration
    from . import library

    lib = cal = None
    label = str(calibration_path) if calibration_path else "paper"
    if library_path:
        lib = core_library.read_any(library_path) if sample is not None else None
    elif scene is not None and len(scene.urushi.library):
        lib = library.library_from_scene(scene)
    if m is None and calibration_path:
        cal = load_calibration(calibration_path)
    elif m is None and scene is not None:
        cal = library.calibration_from_scene(scene)
        label = "scene calibration" if cal.source == "fit" else "paper"
    return resolve_m(m=m, R=R, sample=sample, library=lib, library_file=library_path or None, calibration=cal,
                     calibration_label=label, calibration_file=calibration_path or None, **colour)
