"""One name per setting: a panel field, its property and the CLI flag that sets the same thing say
the same words, and an enum offers the flag's choices (issue 18: labels aligned props ↔ panel ↔ CLI).

The table lists the settings that exist in both places. Words are compared after lower-casing and
dropping units and brackets; ``--no-`` flags switch the property off; a flag's trailing unit (mm,
um, deg) is the property's unit, not a word. The panel's ``text=`` overrides are read from the
panels' source (a background bpy has no UI layout to draw into).
"""

from __future__ import annotations

import argparse
import ast
import re
from pathlib import Path

import pytest

import bpy  # noqa: F401  (required: tests/bpy fail loudly without it)

from urushi.addon import capture_props, fit_props, hdr_props, material_props, roughness_props
from urushi.cli import fit_curved, fit_flat, material, merge, roughness, scene

ROOT = Path(__file__).resolve().parents[2]
#: Abbreviations of flags, spelt out as labels spell them.
SPELT = {"deg": "degrees", "px": "pixel", "ior": "ior"}
UNIT_SUFFIXES = ("mm", "um", "deg")

#: Enum items with no flag value: "Custom" preset = the geometry flags instead of ``--preset``.
EXTRA_ITEMS = {"preset": {"CUSTOM"}}
#: Properties named like a flag of their command that are not that setting: the curved fit's
#: result m (``scene --m`` is the m a capture scene renders); a PropertyGroup's own name.
NOT_SETTINGS = {(capture_props.UrushiCaptureProperties, "m")}
BUILT_IN = {"name", "rna_type"}

#: (property group, property, CLI module, flag). Enum properties must offer the flag's choices.
TABLE = (
    (roughness_props.UrushiRoughnessProperties, "height_unit", roughness, "--height-unit"),
    (roughness_props.UrushiRoughnessProperties, "xy_unit", roughness, "--xy-unit"),
    (roughness_props.UrushiRoughnessProperties, "pitch_x_um", roughness, "--pitch-um"),
    (roughness_props.UrushiRoughnessProperties, "pitch_y_um", roughness, "--pitch-um"),
    (roughness_props.UrushiRoughnessProperties, "detrend", roughness, "--detrend"),
    (roughness_props.UrushiRoughnessProperties, "border", roughness, "--border"),
    (roughness_props.UrushiRoughnessProperties, "normals", roughness, "--normals"),
    (roughness_props.UrushiRoughnessProperties, "k", roughness, "--k"),
    (roughness_props.UrushiRoughnessProperties, "use_crop", roughness, "--crop"),
    (roughness_props.UrushiRoughnessProperties, "use_region", roughness, "--region"),
    (hdr_props.UrushiHDRProperties, "white_frames", merge, "--white"),
    (hdr_props.UrushiHDRProperties, "clip_fraction", merge, "--clip-fraction"),
    (hdr_props.UrushiHDRProperties, "estimator", merge, "--estimator"),
    (hdr_props.UrushiHDRProperties, "white_region", merge, "--white-region"),
    (hdr_props.UrushiHDRProperties, "use_estimated_ratios", merge, "--use-estimated-ratios"),
    (fit_props.UrushiFitFlatProperties, "deg_per_px", fit_flat, "--deg-per-px"),
    (fit_props.UrushiFitFlatProperties, "distance", fit_flat, "--distance-mm"),
    (fit_props.UrushiFitFlatProperties, "light_radius", fit_flat, "--light-radius-mm"),
    (fit_props.UrushiFitFlatProperties, "light_model", fit_flat, "--no-light-model"),
    (fit_props.UrushiFitFlatProperties, "footprint", fit_flat, "--no-footprint"),
    (fit_props.UrushiFitFlatProperties, "model", fit_flat, "--model"),
    (fit_props.UrushiFitFlatProperties, "amplitude", fit_flat, "--amplitude"),
    (fit_props.UrushiFitFlatProperties, "offset", fit_flat, "--offset"),
    (fit_props.UrushiFitFlatProperties, "method", fit_flat, "--method"),
    (fit_props.UrushiFitFlatProperties, "channel", fit_flat, "--channel"),
    (material_props.UrushiMaterialProperties, "m", material, "--m"),
    (material_props.UrushiMaterialProperties, "R", material, "--R"),
    (material_props.UrushiMaterialProperties, "m_v", material, "--m-v"),
    (material_props.UrushiMaterialProperties, "anisotropy_angle", material, "--anisotropy-angle-deg"),
    (material_props.UrushiMaterialProperties, "sample", material, "--sample"),
    (material_props.UrushiMaterialProperties, "library_path", material, "--library"),
    (material_props.UrushiMaterialProperties, "calibration_path", material, "--calibration"),
    (material_props.UrushiMaterialProperties, "builder", material, "--builder"),
    (material_props.UrushiMaterialProperties, "ior", material, "--ior"),
    (material_props.UrushiMaterialProperties, "base_color", material, "--base-color"),
    (material_props.UrushiMaterialProperties, "spectrum_path", material, "--spectrum"),
    (material_props.UrushiMaterialProperties, "illuminant", material, "--illuminant"),
    (capture_props.UrushiCaptureProperties, "preset", scene, "--preset"),
    (capture_props.UrushiCaptureProperties, "camera_distance", scene, "--camera-distance-mm"),
    (capture_props.UrushiCaptureProperties, "camera_tilt", scene, "--camera-tilt-deg"),
    (capture_props.UrushiCaptureProperties, "light_distance", scene, "--light-distance-mm"),
    (capture_props.UrushiCaptureProperties, "light_tilt", scene, "--light-tilt-deg"),
    (capture_props.UrushiCaptureProperties, "light_radius", scene, "--light-radius-mm"),
    (capture_props.UrushiCaptureProperties, "deg_per_px", scene, "--deg-per-px"),
    (capture_props.UrushiCaptureProperties, "width", scene, "--width"),
    (capture_props.UrushiCaptureProperties, "height", scene, "--height"),
    (capture_props.UrushiCaptureProperties, "mesh_path", scene, "--mesh"),
    (capture_props.UrushiCaptureProperties, "mesh_units", scene, "--mesh-units"),
    (capture_props.UrushiCaptureProperties, "hdr_path", fit_curved, "--hdr"),
    (capture_props.UrushiCaptureProperties, "method", fit_curved, "--method"),
    (capture_props.UrushiCaptureProperties, "amplitude", fit_curved, "--amplitude"),
    (capture_props.UrushiCaptureProperties, "profile", fit_curved, "--profile"),
    (capture_props.UrushiCaptureProperties, "ior", fit_curved, "--ior"),
    (capture_props.UrushiCaptureProperties, "noise_target", fit_curved, "--noise-target"),
)


def _words(text: str) -> set[str]:
    """Lower-case words of a label, without bracketed units ("Pitch X (µm)" → {pitch, x})."""
    text = re.sub(r"\([^)]*\)", " ", text.lower())
    return {SPELT.get(w, w) for w in re.findall(r"[a-z0-9]+", text)}


def _flag_words(flag: str) -> set[str]:
    parts = flag.lstrip("-").lower().split("-")
    if parts[0] == "no":
        parts = parts[1:]
    if len(parts) > 1 and parts[-1] in UNIT_SUFFIXES:
        parts = parts[:-1]
    return {SPELT.get(w, w) for w in parts}


def _action(module, flag: str) -> argparse.Action:
    parser = argparse.ArgumentParser()
    module.add_arguments(parser)
    return next(a for a in parser._actions if flag in a.option_strings)


def _panel_texts() -> dict[str, set[str]]:
    """Property name → the ``text=`` labels the panels draw it with (``layout.prop(x, "name", text=…)``)."""
    texts: dict[str, set[str]] = {}
    for path in sorted((ROOT / "panels").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "prop"
                    and len(node.args) >= 2 and isinstance(node.args[1], ast.Constant)):
                for kw in node.keywords:
                    if kw.arg == "text" and isinstance(kw.value, ast.Constant) and kw.value.value:
                        texts.setdefault(node.args[1].value, set()).add(kw.value.value)
    return texts


PANEL_TEXTS = _panel_texts()


@pytest.fixture(scope="module")
def urushi_registered():
    """Registered once for the module: a property group's RNA (labels, enum items) exists once registered."""
    import urushi

    bpy.ops.wm.read_factory_settings(use_empty=True)
    urushi.register()
    try:
        yield
    finally:
        urushi.unregister()


@pytest.mark.parametrize("group, prop, module, flag", TABLE, ids=[f"{r[1]}:{r[3]}" for r in TABLE])
def test_panel_field_property_and_cli_flag_say_the_same(urushi_registered, group, prop, module, flag) -> None:
    rna = group.bl_rna.properties[prop]
    action = _action(module, flag)            # the flag exists
    want = _flag_words(flag)
    assert want <= _words(rna.name), f"{group.__name__}.{prop} is labelled {rna.name!r}; {flag} says {sorted(want)}"
    for text in PANEL_TEXTS.get(prop, ()):
        # The panel may shorten a label of a row ("Y (µm)" under "Pitch X (µm)"), never rename it.
        if len(_words(text)) > 1:
            assert want <= _words(text), f"a panel draws {prop} as {text!r}; {flag} says {sorted(want)}"
    if rna.type == 'ENUM' and action.choices is not None:
        items = {item.identifier for item in rna.enum_items} - EXTRA_ITEMS.get(prop, set())
        assert items == set(action.choices), (prop, flag)


#: Flags a message keeps as they are: the field means the opposite (--no-…), the regex of
#: addon/messages takes lower-case flags only (--R), one flag sets two fields (--pitch-um → X, Y).
KEPT_IN_MESSAGES = {"--no-light-model", "--no-footprint", "--R"}


MESSAGE_ROWS = [r for r in TABLE if r[3] not in KEPT_IN_MESSAGES and r[1] != "pitch_y_um"]


@pytest.mark.parametrize("group, prop, module, flag", MESSAGE_ROWS, ids=[f"{r[1]}:{r[3]}" for r in MESSAGE_ROWS])
def test_an_error_naming_the_flag_names_the_field_in_blender(urushi_registered, group, prop, module, flag) -> None:
    """addon/messages.in_blender_words turns the flag of a core error into the field's label."""
    from urushi.addon import messages

    assert messages.in_blender_words(f"give {flag} 2") == f"give {group.bl_rna.properties[prop].name} 2"


def test_the_table_covers_every_flag_of_a_settings_property(urushi_registered) -> None:
    """A property named like a flag of its command is in the table (a new setting cannot drift)."""
    listed = {(group, prop) for group, prop, _, _ in TABLE}
    modules = {group: {m for g, _, m, _ in TABLE if g is group} for group, _, _, _ in TABLE}
    missing = []
    for group, mods in modules.items():
        flags: set[str] = set()
        for m in mods:
            parser = argparse.ArgumentParser()
            m.add_arguments(parser)
            flags |= {f.lstrip("-").replace("-", "_") for a in parser._actions for f in a.option_strings}
        for prop in group.bl_rna.properties.keys():
            if prop in flags and (group, prop) not in listed | NOT_SETTINGS and prop not in BUILT_IN:
                missing.append(f"{group.__name__}.{prop}")
    assert not missing, missing
