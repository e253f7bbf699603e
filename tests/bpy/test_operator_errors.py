"""Operators and Blender commands on bad input (issue 11): {'ERROR'} and {'CANCELLED'}, no traceback,
the scene unchanged, the user's materials, objects and images never touched.

In background bpy an operator's ERROR report surfaces as ``RuntimeError`` from ``bpy.ops`` (the
operator returned {'CANCELLED'} after reporting); its text is the report. The bad-input corpus rows
of the Blender commands (material, scene, fit-curved) live in tests/core/test_bad_inputs.py and run
here, in-process, where bpy is available.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path
from typing import Callable

import bpy
import numpy as np
import pytest

import urushi.operators
from urushi.core.synthetic import raw_bracket as rb

CORE = Path(__file__).resolve().parents[1] / "core" / "test_bad_inputs.py"
_spec = importlib.util.spec_from_file_location("urushi_bad_input_corpus", CORE)
corpus = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = corpus  # dataclasses look their module up there
_spec.loader.exec_module(corpus)

DATA = ("materials", "objects", "meshes", "images", "cameras", "lights", "worlds", "node_groups", "collections",
        "textures", "texts", "scenes")
#: Operators that change nothing in the .blend (no undo step needed).
NO_DATA_CHANGE = {"urushi.doctor", "urushi.library_export",
                  "urushi.library_publish", "urushi.register_asset_library", "urushi.open_image"}  # files, prefs, UI
OUR_TRACEBACK = re.compile(r"Traceback|File \".*urushi|line \d+, in ")


def inventory() -> dict[str, list[str]]:
    return {kind: sorted(x.name for x in getattr(bpy.data, kind)) for kind in DATA}


@pytest.fixture()
def user_data(registered):
    """The user's own material, object and image, as a user would have them before running Urushi."""
    mat = bpy.data.materials.new("My Lacquer")
    mat.diffuse_color = (0.6, 0.1, 0.05, 1.0)
    mesh = bpy.data.meshes.new("My Mesh")
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    obj = bpy.data.objects.new("My Bowl", mesh)
    obj.data.materials.append(mat)
    bpy.context.scene.collection.objects.link(obj)
    img = bpy.data.images.new("My Photo", 4, 4, float_buffer=True)
    img.pixels = [0.25] * 64
    return mat, obj, img


def assert_user_data_intact(user_data) -> None:
    mat, obj, img = user_data
    assert bpy.data.materials.get("My Lacquer") == mat and tuple(mat.diffuse_color) == pytest.approx((0.6, 0.1, 0.05, 1))
    assert bpy.data.objects.get("My Bowl") == obj and obj.data.materials[0] == mat and len(obj.data.vertices) == 3
    assert bpy.data.images.get("My Photo") == img and img.pixels[0] == pytest.approx(0.25)


# --------------------------------------------------------------------------- operators on bad input


def _text(d: Path, name: str, content: str) -> Path:
    (d / name).write_text(content, encoding="utf-8")
    return d / name


def _bracket_with_text(d: Path) -> None:
    frames = rb.write_bracket(np.ones((48, 48, 3)), d, [0.01, 0.04], gain_dn_per_unit=1000.0)
    props = bpy.context.scene.urushi.hdr
    for path in [*frames, _text(d, "notes.dng", "exposure notes\n")]:
        item = props.frames.add()
        item.name, item.filepath = path.name, str(path)
    props.output_path = str(d / "merged.exr")


def _set(group: str, **values) -> Callable[[Path], None]:
    def setup(d: Path) -> None:
        props = getattr(bpy.context.scene.urushi, group)
        for key, value in values.items():
            setattr(props, key, value(d) if callable(value) else value)
    return setup


def _noface(d: Path) -> str:
    return str(_text(d, "cup.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"))


def _photo(d: Path) -> str:
    from urushi.core import hdr

    rgb = np.full((8, 8, 3), 0.5, np.float32)
    hdr.HDRImage(rgb=rgb, valid=np.ones((8, 8), bool), variance=np.full(rgb.shape, np.nan, np.float32),
                 meta={}).write(d / "photo.exr", variance=False)
    return str(d / "photo.exr")


#: (id, setup(d), call(d), regex of the report). Each must raise RuntimeError with that ERROR report.
OPERATOR_CASES = [
    ("measure_roughness:empty-file", lambda d: _text(d, "scan.csv", ""),
     lambda d: bpy.ops.urushi.measure_roughness(filepath=str(d / "scan.csv")), r"no numeric line found"),
    ("measure_roughness:hostile-x3p", lambda d: _zip_traversal(d),
     lambda d: bpy.ops.urushi.measure_roughness(filepath=str(d / "bad.x3p")), r"path traversal"),
    ("merge_hdr:no-frames", None, lambda d: bpy.ops.urushi.merge_hdr(), r"No bracket: add the RAW frames first"),
    ("merge_hdr:text-renamed-dng", _bracket_with_text, lambda d: bpy.ops.urushi.merge_hdr(),
     r"notes\.dng: not a RAW file LibRaw can read"),
    ("fit_flat:text-renamed-exr", _set("fit_flat", source="FILE", filepath=lambda d: str(_text(d, "f.exr", "text"))),
     lambda d: bpy.ops.urushi.fit_flat(), r"not an image OpenImageIO can read"),
    ("fit_flat:no-image", _set("fit_flat", source="IMAGE"), lambda d: bpy.ops.urushi.fit_flat(), r"no Image chosen"),
    ("library_import:truncated-json", lambda d: _text(d, "lib.json", '{"format": '),
     lambda d: bpy.ops.urushi.library_import(filepath=str(d / "lib.json")), r"not valid JSON"),
    ("library_export:missing-folder", None,
     lambda d: bpy.ops.urushi.library_export(filepath=str(d / "no" / "lib.json")), r"does not exist"),
    ("calibrate:empty-library", None, lambda d: bpy.ops.urushi.calibrate(), r"needs at least 2"),
    ("create_material:unknown-sample", _set("material", source="SAMPLE", sample="no such sample"),
     lambda d: bpy.ops.urushi.create_material(), r"no sample named 'no such sample'"),
    ("create_material:bad-spectrum", _set("material", source="M", m=0.01,
                                          spectrum_path=lambda d: str(_text(d, "s.csv", "wavelength_nm,value\n"))),
     lambda d: bpy.ops.urushi.create_material(), r"s\.csv"),
    ("material_from_maps:folder-without-maps", lambda d: _text(d, "notes.txt", "x"),
     lambda d: bpy.ops.urushi.material_from_maps(directory=str(d)), r"holds no maps\.json; give the folder"),
    ("material_from_maps:other-json", lambda d: _text(d, "maps.json", '{"format": "urushi-library"}'),
     lambda d: bpy.ops.urushi.material_from_maps(directory=str(d)), r"not a maps description"),
    ("material_from_maps:mesh-without-uv", lambda d: _maps_and_mesh_without_uv(d),
     lambda d: bpy.ops.urushi.material_from_maps(directory=str(d / "maps")), r"needs? a mesh with faces and a UV map"),
    ("build_capture_scene:obj-without-faces", _set("capture", mesh_path=_noface),
     lambda d: bpy.ops.urushi.build_capture_scene(), r"the mesh has no faces"),
    ("fit_curved:text-renamed-exr", _set("capture", hdr_path=lambda d: str(_text(d, "p.exr", "text"))),
     lambda d: bpy.ops.urushi.fit_curved(), r"p\.exr: not an image OpenImageIO can read"),
    # Never a fallback to the user's scene: its other objects would be in the renders.
    ("fit_curved:no-capture-scene", _set("capture", hdr_path=_photo),
     lambda d: bpy.ops.urushi.fit_curved(), r"no capture scene to render: press Build Capture Scene first"),
]


def _maps_and_mesh_without_uv(d: Path) -> None:
    """A good maps folder, and a selected mesh without a UV map to put it on."""
    from urushi.core.heightmap import make_heightmap
    from urushi.core.maps import files, make_maps
    from urushi.core.synthetic.surfaces import random_surface

    s = random_surface((24, 24), (2e-6, 2e-6), 0.04, 6e-6)
    (d / "maps").mkdir()
    files.write(make_maps(make_heightmap(s.z, s.pitch), window_m=10e-6), d / "maps")
    mesh = bpy.data.meshes.new("no uv")
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    obj = bpy.data.objects.new("no uv", mesh)
    bpy.context.scene.collection.objects.link(obj)
    for other in bpy.context.scene.objects:
        other.select_set(other == obj)


def _zip_traversal(d: Path) -> None:
    import zipfile

    with zipfile.ZipFile(d / "bad.x3p", "w") as zf:
        zf.writestr("main.xml", "<a/>")
        zf.writestr("../../escape.txt", "x")


@pytest.mark.parametrize("case", OPERATOR_CASES, ids=[c[0] for c in OPERATOR_CASES])
def test_operator_reports_error_and_changes_nothing(case, user_data, tmp_path: Path) -> None:
    _, setup, call, pattern = case
    if setup is not None:
        setup(tmp_path)
    before_files = sorted(p.name for p in tmp_path.rglob("*"))
    before = inventory()
    with pytest.raises(RuntimeError) as info:
        call(tmp_path)
    message = str(info.value)
    assert message.startswith("Error: ") and re.search(pattern, message), message
    assert not OUR_TRACEBACK.search(message), f"traceback text in the report: {message}"
    assert inventory() == before, "a failed operator added or removed data"
    assert sorted(p.name for p in tmp_path.rglob("*")) == before_files, "a failed operator wrote a file"
    assert_user_data_intact(user_data)


def test_every_data_changing_operator_has_undo() -> None:
    for cls in urushi.operators.classes:
        if cls.bl_idname in NO_DATA_CHANGE:
            continue
        assert {"REGISTER", "UNDO"} <= set(cls.bl_options), f"{cls.bl_idname}: bl_options {cls.bl_options}"


def test_every_file_reading_operator_has_a_bad_input_case() -> None:
    """Operators that read user files or data must appear in OPERATOR_CASES."""
    reading = {"measure_roughness", "merge_hdr", "fit_flat", "library_import", "calibrate", "create_material",
               "material_from_maps", "build_capture_scene", "fit_curved"}
    covered = {c[0].split(":")[0] for c in OPERATOR_CASES}
    assert reading <= covered
    existing = {cls.bl_idname.split(".", 1)[1] for cls in urushi.operators.classes}
    assert covered <= existing


def test_successful_material_never_overwrites_a_user_material_of_the_same_name(user_data) -> None:
    """Building a material named like the user's gives a new, uniquely named one."""
    from urushi.addon import materials

    mat, _, _ = user_data
    made = materials.build_material("My Lacquer", 0.01)
    assert made != mat and made.name != "My Lacquer"
    assert_user_data_intact(user_data)


def test_rebuilding_a_user_material_in_place_is_refused(user_data) -> None:
    from urushi.addon import materials
    from urushi.core.util.errors import UrushiInputError

    mat, _, _ = user_data
    with pytest.raises(UrushiInputError, match="was not made by Urushi"):
        materials.build_material("x", 0.01, update_existing=mat)
    assert_user_data_intact(user_data)


# --------------------------------------------------------------------------- the Blender commands' corpus rows


@pytest.fixture(scope="module")
def kit(tmp_path_factory):
    return corpus.Kit(tmp_path_factory.mktemp("kit"))


BPY_ROWS = [r for r in corpus.ERRORS if r.command in corpus.BPY_COMMANDS]


@pytest.mark.parametrize("row", BPY_ROWS, ids=[r.id for r in BPY_ROWS])
def test_blender_command_refuses_bad_input(row, kit, tmp_path: Path, capfd, registered) -> None:
    before = inventory()
    corpus.run_row(row, tmp_path, kit, capfd)
    assert inventory() == before


#: Rows whose file OpenImageIO reads: with bpy loaded it is Blender's OpenImageIO (5.x), whose OpenEXR
#: prints its complaints straight to stderr; they must end up inside the one error line.
IMAGE_ROWS = [r for r in corpus.CORE_ROWS if "exr" in r.id or "tiff" in r.id]


@pytest.mark.parametrize("row", IMAGE_ROWS, ids=[r.id for r in IMAGE_ROWS])
def test_damaged_images_give_one_line_with_blender_loaded(row, kit, tmp_path: Path, capfd) -> None:
    assert "bpy" in sys.modules
    line = corpus.run_row(row, tmp_path, kit, capfd)  # exactly one stderr line, on the C level too
    assert "\n" not in line
