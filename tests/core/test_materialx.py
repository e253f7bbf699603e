"""core.export.materialx: .mtlx documents that MaterialX's own validator accepts, with the measured numbers."""

from __future__ import annotations

import math

import MaterialX as mx  # the validator (pinned in requirements/pins.txt)
import pytest

from urushi.core.export import materialx
from urushi.core.optics import ggx_match
from urushi.core.util.errors import UrushiInputError


DOC = 'm = 0.0193 from R = 0.256 (eq. 13); WARNING: R < 0.3 & "extrapolated"'
INPUTS = {"standard_surface": ("specular_roughness", "specular_IOR", "base_color"),
          "open_pbr_surface": ("specular_roughness", "specular_ior", "base_color")}


def _load(text: str):
    doc = mx.createDocument()
    mx.readFromXmlString(doc, text)
    stdlib = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), stdlib)
    doc.setDataLibrary(stdlib)
    return doc


@pytest.mark.parametrize("shader", sorted(materialx.SHADERS))
def test_document_validates_and_carries_the_measured_numbers(shader) -> None:
    m, ior, base = 0.0193, 1.54, (0.444895, 0.0286088, 0.0420703)
    doc = _load(materialx.document("sake cup (red)", m=m, ior=ior, base_color=base, shader=shader,
                                   doc=DOC))
    valid, message = doc.validate()
    assert valid, message
    (material,) = doc.getMaterialNodes()
    assert material.getName() == "M_sake_cup_red" and material.getDocString() == DOC   # escaped, intact
    (surface,) = mx.getShaderNodes(material)
    assert surface.getCategory() == shader and surface.getNodeDef() is not None  # a real stdlib node
    rough, ior_name, color = INPUTS[shader]
    alpha, _ = ggx_match.ggx_alpha_for_beckmann(m)
    assert surface.getInputValue(rough) == pytest.approx(math.sqrt(alpha), rel=1e-7)
    assert alpha / m == pytest.approx(1.2009, abs=1e-3)
    assert surface.getInputValue(ior_name) == pytest.approx(ior)
    assert tuple(surface.getInputValue(color)) == pytest.approx(base, rel=1e-6)


def test_rough_surface_stays_in_range_and_names_are_valid() -> None:
    alpha, _ = ggx_match.ggx_alpha_for_beckmann(1.0)
    assert materialx.ggx_roughness(1.0) == pytest.approx(math.sqrt(min(alpha, 1.0))) and alpha <= 1.0
    assert materialx.valid_name("2 PVC / grey") == "_2_PVC_grey"
    doc = _load(materialx.document("2 PVC / grey", m=1.0, ior=1.5, base_color=(0.2, 0.2, 0.2)))
    assert doc.validate()[0]


@pytest.mark.parametrize("kwargs, words", [
    ({"shader": "phong"}, "unknown"), ({"m": 0.0}, "m = 0"), ({"ior": 1.0}, "IOR"), ({"m": float("nan")}, "m = nan")])
def test_bad_arguments_are_input_errors(kwargs, words) -> None:
    args = {"m": 0.01, "ior": 1.5, "base_color": (0.1, 0.1, 0.1), **kwargs}
    with pytest.raises(UrushiInputError, match=words):
        materialx.document("x", **args)


def test_write_is_atomic_and_needs_the_suffix(tmp_path) -> None:
    out = materialx.write(tmp_path / "cup.mtlx", "cup", m=0.01, ior=1.5, base_color=(0.1, 0.1, 0.1))
    assert _load(out.read_text()).validate()[0]
    with pytest.raises(UrushiInputError, match="--mtlx"):
        materialx.write(tmp_path / "cup.xml", "cup", m=0.01, ior=1.5, base_color=(0.1, 0.1, 0.1))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cup.mtlx"]
