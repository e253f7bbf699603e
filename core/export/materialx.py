"""A measured material as a MaterialX document (``.mtlx``), without MaterialX installed.

MaterialX's physically based surfaces are GGX microfacet models with α = roughness²
(Autodesk Standard Surface 1.0.1 §"Specular"; OpenPBR Surface 1.1 §"Specular"), the same
convention as Blender's Principled BSDF. A Beckmann m (eq. 10) therefore becomes
``specular_roughness = √(k·m)`` with k from the shape match of
:func:`urushi.core.optics.ggx_match.ggx_alpha_for_beckmann` (k ≈ 1.20; docs/materials.md),
α clamped to 1 as every renderer does. The dielectric Fresnel is given by the IOR
(``specular_IOR`` / ``specular_ior``); the diffuse colour S_d is the base colour at weight 1.

Two shading models, one dispatcher (:data:`SHADERS`): ``standard_surface`` (MaterialX 1.38+,
read by most renderers) and ``open_pbr_surface`` (MaterialX 1.39+). The document is plain
XML (written as text: no XML parser is imported, see tests/core/test_security.py); tests validate it with MaterialX's own
``Document.validate`` against the standard data libraries (tests/core/test_materialx.py).

Example
-------
>>> text = document("sake cup", m=0.0193, ior=1.5, base_color=(0.44, 0.03, 0.04))
>>> '<standard_surface name="SR_sake_cup"' in text
True
"""

from __future__ import annotations

import html
import math
import re
from pathlib import Path
from typing import Callable, Sequence

from ..optics import ggx_match
from ..util.atomic import write_text_atomic
from ..util.errors import UrushiInputError

#: MaterialX version the documents declare (both shading models exist in it).
MTLX_VERSION = "1.39"


def _standard_surface(base: Sequence[float], spec: Sequence[float], roughness: float,
                      ior: float) -> tuple[str, list[tuple[str, str, str]]]:
    return "standard_surface", [
        ("base", "float", "1"), ("base_color", "color3", _vec(base)), ("metalness", "float", "0"),
        ("specular", "float", "1"), ("specular_color", "color3", _vec(spec)),
        ("specular_roughness", "float", _num(roughness)), ("specular_IOR", "float", _num(ior))]


def _open_pbr_surface(base: Sequence[float], spec: Sequence[float], roughness: float,
                      ior: float) -> tuple[str, list[tuple[str, str, str]]]:
    return "open_pbr_surface", [
        ("base_weight", "float", "1"), ("base_color", "color3", _vec(base)), ("base_metalness", "float", "0"),
        ("specular_weight", "float", "1"), ("specular_color", "color3", _vec(spec)),
        ("specular_roughness", "float", _num(roughness)), ("specular_ior", "float", _num(ior))]


#: Shading model → inputs builder (base colour, specular colour, roughness, IOR → node, inputs).
SHADERS: dict[str, Callable[..., tuple[str, list[tuple[str, str, str]]]]] = {
    "standard_surface": _standard_surface,
    "open_pbr_surface": _open_pbr_surface,
}


def _num(value: float) -> str:
    return f"{float(value):.9g}"


def _vec(values: Sequence[float]) -> str:
    return ", ".join(_num(v) for v in values)


def valid_name(name: str) -> str:
    """A MaterialX element name from any text: letters, digits and ``_``, not starting with a digit."""
    cleaned = re.sub(r"[^A-Za-z0-9_]+", "_", name.strip()).strip("_") or "material"
    return f"_{cleaned}" if cleaned[0].isdigit() else cleaned


def ggx_roughness(m: float) -> float:
    """``specular_roughness`` of a GGX surface matched to Beckmann ``m``: √min(k·m, 1)."""
    alpha, _ = ggx_match.ggx_alpha_for_beckmann(m)
    return math.sqrt(min(alpha, 1.0))


def document(name: str, *, m: float, ior: float, base_color: Sequence[float],
             specular_color: Sequence[float] = (1.0, 1.0, 1.0), shader: str = "standard_surface",
             doc: str = "") -> str:
    """The ``.mtlx`` text of one measured material.

    Parameters
    ----------
    name
        Material name (made a valid MaterialX name: ``M_<name>``, shader ``SR_<name>``).
    m
        Beckmann roughness (RMS slope, eq. 10), dimensionless, 0 < m <= 1.
    ior
        Refractive index (dimensionless, > 1).
    base_color, specular_color
        Linear Rec.709 RGB (MaterialX's default ``lin_rec709`` colour space), 0…1.
    shader
        A key of :data:`SHADERS`.
    doc
        Provenance text for the material's ``doc`` attribute (m, R, calibration, warnings).
    """
    if shader not in SHADERS:
        raise UrushiInputError(f"MaterialX shader {shader!r} is unknown; use one of {', '.join(SHADERS)}")
    if not (math.isfinite(m) and 0.0 < m <= 1.0):
        raise UrushiInputError(f"Beckmann m = {m:g} must be in (0, 1]")
    if not (math.isfinite(ior) and ior > 1.0):
        raise UrushiInputError(f"IOR = {ior:g} must be above 1")
    node, inputs = SHADERS[shader](base_color, specular_color, ggx_roughness(m), ior)
    ident = valid_name(name)
    doc_attr = f' doc="{html.escape(doc, quote=True)}"' if doc else ""
    lines = ['<?xml version="1.0"?>', f'<materialx version="{MTLX_VERSION}" colorspace="lin_rec709">',
             f'  <{node} name="SR_{ident}" type="surfaceshader">']
    lines += [f'    <input name="{n}" type="{kind}" value="{value}" />' for n, kind, value in inputs]
    lines += [f'  </{node}>', f'  <surfacematerial name="M_{ident}" type="material"{doc_attr}>',
              f'    <input name="surfaceshader" type="surfaceshader" nodename="SR_{ident}" />',
              '  </surfacematerial>', '</materialx>']
    return "\n".join(lines) + "\n"


def write(path: str | Path, name: str, **kwargs) -> Path:
    """Write :func:`document` atomically to ``path`` (must end in ``.mtlx``); return the path."""
    path = Path(path)
    if path.suffix.lower() != ".mtlx":
        raise UrushiInputError(f"{path}: a MaterialX document must end in .mtlx; use --mtlx NAME.mtlx")
    return write_text_atomic(path, document(name, **kwargs))
