"""Maps in the sample library (``maps_dir``, ``maps_sha256``; docs/library.md) and in its published assets:
the maps' images are packed into the asset material, so it works without the folder (5.2 and 4.2)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import bpy  # noqa: E402  (required: tests/bpy fail loudly without it)

from urushi.addon import assets, material_maps  # noqa: E402
from urushi.core.calibration import library as core_library  # noqa: E402
from urushi.core.heightmap import make_heightmap  # noqa: E402
from urushi.core.maps import files, make_maps  # noqa: E402
from urushi.core.synthetic.surfaces import random_surface  # noqa: E402
from urushi.core.util.errors import UrushiInputError  # noqa: E402


def _maps(folder: Path) -> Path:
    """A real ``urushi maps`` folder of a small random surface (48², 2 µm pitch)."""
    s = random_surface((48, 48), (2e-6, 2e-6), 0.05, 6e-6)
    folder.mkdir(parents=True)
    files.write(make_maps(make_heightmap(s.z, s.pitch), window_m=30e-6, tileable="periodic", m_from="geometric"),
                folder)
    return folder


def test_sample_keeps_its_maps_through_json_and_csv(tmp_path) -> None:
    fields = material_maps.library_fields(_maps(tmp_path / "maps"))
    assert fields["maps_sha256"] == core_library.sha256_file(tmp_path / "maps" / "maps.json")
    lib = core_library.Library(samples=(core_library.make_sample("tray", R=0.05, **fields),))
    for path, save in ((tmp_path / "lib.json", core_library.save), (tmp_path / "lib.csv", core_library.to_csv)):
        save(lib, path)
        back = core_library.read_any(path).get("tray")
        assert (back.maps_dir, back.maps_sha256) == (fields["maps_dir"], fields["maps_sha256"]), path
    with pytest.raises(UrushiInputError, match="maps_sha256: is given without maps_dir"):
        core_library.make_sample("x", maps_sha256=fields["maps_sha256"])
    with pytest.raises(UrushiInputError, match="maps_dir: 3 must be text"):
        core_library.make_sample("x", maps_dir=3)


def test_published_asset_packs_the_sample_maps(empty_scene, tmp_path) -> None:
    folder = _maps(tmp_path / "maps")
    lib = core_library.Library(samples=(core_library.make_sample("textured tray", kind="lacquer", m=0.01,
                                                                 **material_maps.library_fields(folder)),
                                        core_library.make_sample("plain", m=0.02)))
    out = tmp_path / "assets" / "Measured.blend"
    out.parent.mkdir()
    result = assets.publish(lib, out, previews=False)
    shutil.rmtree(folder)  # the asset must not need the folder
    bpy.ops.wm.read_factory_settings(use_empty=True)
    with bpy.data.libraries.load(str(out), assets_only=True) as (src, dst):
        dst.materials = src.materials
    textured, plain = (bpy.data.materials[n] for n in result.assets)
    for name in (material_maps.NODE_NORMAL_IMAGE, material_maps.NODE_M_IMAGE):
        image = textured.node_tree.nodes[name].image
        assert image.packed_file is not None and tuple(image.size) == (48, 48), name
    assert material_maps.NODE_NORMAL_IMAGE not in plain.node_tree.nodes  # a sample without maps stays plain


def test_publish_refuses_maps_that_changed_since_the_sample(empty_scene, tmp_path) -> None:
    folder = _maps(tmp_path / "maps")
    sample = core_library.make_sample("tray", m=0.01, **material_maps.library_fields(folder))
    (folder / "maps.json").write_text((folder / "maps.json").read_text().replace('"version": 1', '"version":  1'))
    with pytest.raises(UrushiInputError, match="changed since the sample recorded its maps_sha256"):
        assets.publish(core_library.Library(samples=(sample,)), tmp_path / "a.blend", previews=False)
    assert not (tmp_path / "a.blend").exists()


def test_scene_library_keeps_the_maps_for_publish(registered, tmp_path) -> None:
    """Publish as Assets from the panel goes through the scene's library: its samples keep their maps."""
    from urushi.addon import library

    folder = _maps(tmp_path / "maps")
    scene = bpy.context.scene
    sample = core_library.make_sample("textured tray", kind="lacquer", m=0.01, **material_maps.library_fields(folder))
    library.merge_into_scene(scene, core_library.Library(samples=(sample,)))
    back = library.library_from_scene(scene).get("textured tray")
    assert (back.maps_dir, back.maps_sha256) == (sample.maps_dir, sample.maps_sha256)
    out = tmp_path / "Measured.blend"
    result = assets.publish(library.library_from_scene(scene), out, previews=False)
    with bpy.data.libraries.load(str(out), assets_only=True) as (src, dst):
        dst.materials = [n for n in src.materials if n == result.assets[0]]
    image = dst.materials[0].node_tree.nodes[material_maps.NODE_M_IMAGE].image
    assert image.packed_file is not None
