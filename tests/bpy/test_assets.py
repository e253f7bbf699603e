"""The "Urushi Measured" asset library: published .blend files hold asset-marked materials with
catalog, tags, description (provenance and warnings), metadata and a preview (5.2 and 4.2)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import bpy  # noqa: E402  (required: tests/bpy fail loudly without it)

from urushi.addon import assets, library, materials  # noqa: E402
from urushi.core.calibration import library as core_library  # noqa: E402
from urushi.core.export import asset_catalog  # noqa: E402


def _load_assets(path):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    with bpy.data.libraries.load(str(path), assets_only=True) as (src, dst):
        dst.materials = src.materials
    return {m.name: m for m in bpy.data.materials}


def _preview(material) -> np.ndarray:
    w, h = material.preview.image_size
    px = np.empty(w * h * 4, np.float32)
    material.preview.image_pixels_float.foreach_get(px)
    return px.reshape(h, w, 4)


def _library() -> core_library.Library:
    own = core_library.Library(samples=(
        core_library.make_sample("my tray", kind="lacquer", R=0.01),        # eq. 13 clamps m: a warning
        core_library.make_sample("unmeasured", kind="paint"),                # neither m nor R: skipped
    ))
    return core_library.merge(core_library.presets(), own).library


def test_published_blend_has_assets_with_catalog_tags_description_preview(empty_scene, tmp_path):
    out = tmp_path / "lib" / "Urushi Measured.blend"
    out.parent.mkdir()
    (out.parent / asset_catalog.CATALOG_FILE).write_text(
        "VERSION 1\n\n0e0e0e0e-0000-4000-8000-000000000001:My Stuff:My Stuff\n", encoding="utf-8")
    result = assets.publish(_library(), out, preview_size=48)
    assert result.skipped == (("unmeasured", "sample 'unmeasured' has neither m nor R; measure one of them first"),)
    assert len(bpy.data.materials) == 0          # the open file is left as it was

    catalogs = asset_catalog.parse_catalogs(result.catalog_file.read_text(encoding="utf-8"))
    assert catalogs["My Stuff"] == "0e0e0e0e-0000-4000-8000-000000000001"   # the user's catalog is kept
    assert {"Urushi Measured", "Urushi Measured/Lacquer", "Urushi Measured/Plastic"} <= set(catalogs)

    mats = _load_assets(out)
    assert set(mats) == set(result.assets) and len(mats) == 9
    cup, pvc, tray = mats["Urushi sake cup"], mats["Urushi PVC"], mats["Urushi my tray"]
    for mat in mats.values():
        assert mat.asset_data is not None and materials.is_urushi_material(mat)
    assert cup.asset_data.catalog_id == catalogs["Urushi Measured/Lacquer"]
    assert pvc.asset_data.catalog_id == catalogs["Urushi Measured/Plastic"]
    assert [t.name for t in pvc.asset_data.tags] == ["plastic", "from the paper", "glossy", "m 0.001–0.003"]
    assert "semi-gloss" in [t.name for t in cup.asset_data.tags]
    assert "Beckmann m = 0.01897" in cup.asset_data.description and "eq. 13" in cup.asset_data.description
    assert cup.asset_data["urushi"]["m"] == pytest.approx(0.0189736, rel=1e-6)
    assert pvc.asset_data["urushi"]["ior"] == pytest.approx(1.54)
    # The warning travels: in the provenance, the asset metadata and the description.
    assert "clamped" in materials.material_provenance(tray)["input_warnings"][0]
    assert "WARNING:" in tray.asset_data.description and "clamped" in tray.asset_data["urushi"]["warnings"]
    # Nothing Blender 5.2.2's asset indexer segfaults on (NaN, lists of strings: provenance.asset_metadata).
    for mat in mats.values():
        for key, value in mat.asset_data["urushi"].to_dict().items():
            values = value if isinstance(value, list) else [value]
            assert all(isinstance(v, str) or np.isfinite(v) for v in values), (mat.name, key, value)
    assert "R" not in pvc.asset_data["urushi"] and tray.asset_data["urushi"]["R"] == pytest.approx(0.01)
    # Previews: rendered swatches, the red cup is red, the black PVC dark.
    assert tuple(cup.preview.icon_size) == (assets.ICON_SIZE, assets.ICON_SIZE)
    red, black = _preview(cup), _preview(pvc)
    assert red.shape == (48, 48, 4) and black.shape == (48, 48, 4)
    centre = (slice(16, 32), slice(16, 32))
    assert red[centre][..., 0].mean() > 2 * red[centre][..., 1].mean()
    assert black[centre][..., :3].mean() < red[centre][..., 0].mean()


def test_assets_keep_their_names_when_the_open_file_has_materials_of_those_names(empty_scene, tmp_path):
    """A scene where a sample was applied already holds "Urushi PVC": the asset is still "Urushi PVC"
    (not "Urushi PVC.001"), and the scene's material keeps its name and its users."""
    mine = bpy.data.materials.new("Urushi PVC")
    mine.use_fake_user = True
    out = tmp_path / "lib.blend"
    result = assets.publish(core_library.presets(), out, previews=False)
    assert "Urushi PVC" in result.assets and not any(name.endswith(".001") for name in result.assets)
    assert [m.name for m in bpy.data.materials] == ["Urushi PVC"] and bpy.data.materials[0] == mine
    assert "Urushi PVC" in _load_assets(out)


def test_republishing_keeps_catalog_ids(empty_scene, tmp_path):
    first = assets.publish(core_library.presets(), tmp_path / "a.blend", previews=False)
    text = first.catalog_file.read_text(encoding="utf-8")
    assets.publish(core_library.presets(), tmp_path / "a.blend", previews=False)
    assert first.catalog_file.read_text(encoding="utf-8") == text


def test_register_library_once(empty_scene, tmp_path):
    libraries = bpy.context.preferences.filepaths.asset_libraries
    name = assets.register_library(tmp_path)
    try:
        assert assets.register_library(tmp_path) == name
        assert sum(1 for lib in libraries if lib.name == name) == 1
    finally:
        libraries.remove(libraries[name])


def test_publish_operator_uses_the_scene_library_and_calibration(registered, tmp_path):
    scene = bpy.context.scene
    assert not bpy.ops.urushi.library_publish.poll()      # empty library: greyed, with a reason
    library.add_or_update_sample(scene, "plate", kind="plastic", R=0.05, m=0.003)
    out = tmp_path / "Scene Assets.blend"
    assert bpy.ops.urushi.library_publish(filepath=str(out), register_library=False) == {'FINISHED'}
    names = {m.name for m in _load_assets(out).values() if m.asset_data is not None}
    assert names == {"Urushi plate"}


def test_cli_library_publish(tmp_path):
    out = tmp_path / "Measured.blend"
    done = subprocess.run([sys.executable, "-m", "urushi", "library", "publish", "--presets", "--no-previews",
                           "-o", str(out), "--json"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    payload = json.loads(done.stdout)
    assert len(payload["assets"]) == 8 and payload["skipped"] == []
    assert (tmp_path / asset_catalog.CATALOG_FILE).is_file() and out.is_file()
