"""addon.meshes: Blender's importers give the core readers' mesh and winding; Blender's BVH the NumPy BVH's hits."""

from __future__ import annotations

import numpy as np
import pytest

import bpy  # noqa: E402  (required: tests/bpy fail loudly without it)

from urushi.addon import meshes, scenes  # noqa: E402
from urushi.core.capture import mesh_io, raycast  # noqa: E402
from urushi.core.synthetic import shapes  # noqa: E402
from urushi.core.util.errors import UrushiInputError  # noqa: E402


def _files(tmp_path):
    cup = shapes.sake_cup()
    reversed_cup = mesh_io.make_mesh(cup.vertices, cup.faces[:, ::-1])
    mesh_io.write_obj(cup, tmp_path / "cup.obj")
    mesh_io.write_ply(cup, tmp_path / "cup.ply")
    mesh_io.write_ply(cup, tmp_path / "cup_ascii.ply", binary=False)
    mesh_io.write_obj(reversed_cup, tmp_path / "reversed.obj")
    (tmp_path / "normals.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 -1\n"
                                          "f 1//1 2//1 3//1\nf 2//1 4//1 3//1\n")
    return ["cup.obj", "cup.ply", "cup_ascii.ply", "reversed.obj", "normals.obj"]


def test_blender_import_gives_the_core_readers_mesh(empty_scene, tmp_path, capfd) -> None:
    for name in _files(tmp_path):
        obj, mesh = meshes.import_mesh(tmp_path / name, "mm")
        core = mesh_io.read_mesh(tmp_path / name, "mm")
        assert mesh.n_faces == core.n_faces and mesh.n_vertices == core.n_vertices, name
        assert np.allclose(np.sort(mesh.vertices, axis=0), np.sort(core.vertices, axis=0), atol=1e-8), name
        # Same winding: every face's normal has the core reader's direction (matched by centre).
        key = lambda m: np.lexsort(np.round(m.triangles().mean(axis=1), 9).T)  # noqa: E731
        dots = np.sum(mesh.face_normals()[key(mesh)] * core.face_normals()[key(core)], axis=1)
        assert np.all(dots > 0.99), name
        assert bool(mesh.notes) == bool(core.notes), name
        co = np.empty(3 * len(obj.data.vertices))
        obj.data.vertices.foreach_get("co", co)
        assert np.abs(co).max() == pytest.approx(np.abs(core.vertices).max(), rel=1e-6)  # metres in the data
        assert tuple(obj.scale) == (1.0, 1.0, 1.0) and obj.name in bpy.context.scene.objects
    out, err = capfd.readouterr()
    assert "import of" not in out + err  # Blender's importer timings stay out of the command's output


def test_file_normals_are_kept_as_custom_normals(empty_scene, tmp_path) -> None:
    _files(tmp_path)
    obj, mesh = meshes.import_mesh(tmp_path / "normals.obj", "m")
    assert "rewound to follow the normals" in mesh.notes[0]
    assert obj.data.has_custom_normals
    assert np.allclose(mesh.face_normals(), [0, 0, -1])
    obj.data.calc_loop_triangles()
    split = np.empty(9 * len(obj.data.loop_triangles))
    obj.data.loop_triangles.foreach_get("split_normals", split)
    assert np.allclose(split.reshape(-1, 3), [0, 0, -1], atol=1e-4)


@pytest.mark.parametrize("name, body, words", [
    ("lies.ply", b"ply\nformat ascii 1.0\nelement vertex 10000000\nproperty float x\nproperty float y\n"
                 b"property float z\nend_header\n0 0 0\n", r"lies\.ply:3: the header declares 10000000"),
    ("word.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                 b"element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 x\n3 0 1 2\n",
     r"word\.ply:12: 'x' is not a number"),
    ("big.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999999\n", r"big\.obj:4: cannot read"),
    ("empty.obj", b"", "no vertices"),
    ("cloud.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"),
])
def test_damaged_files_get_the_core_readers_error(empty_scene, tmp_path, name, body, words) -> None:
    (tmp_path / name).write_bytes(body)
    before = set(bpy.data.objects)
    with pytest.raises(UrushiInputError, match=words):
        meshes.import_mesh(tmp_path / name)
    assert set(bpy.data.objects) == before


@pytest.mark.parametrize("mesh", [shapes.sake_cup(), shapes.grooved_plate(), shapes.sphere(0.04, 24, 48)])
def test_blender_bvh_gives_the_numpy_bvh_hits(empty_scene, mesh) -> None:
    rng = np.random.default_rng(3)
    faces = rng.choice(mesh.n_faces, 300)
    origins, dirs = mesh.triangles()[faces].mean(axis=1), rng.normal(size=(300, 3))
    t_min = 1e-9 * float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))
    ours = raycast.NumpyBVH(mesh).cast(origins, dirs, skip_faces=faces, t_min=t_min)
    blender = meshes.BlenderRayCaster(mesh).cast(origins, dirs, skip_faces=faces, t_min=t_min)
    # BVHTree works in single precision: a ray grazing an edge may differ, nothing more.
    assert np.mean(ours.hit == blender.hit) >= 0.99
    both = ours.hit & blender.hit
    assert np.mean(ours.face[both] == blender.face[both]) >= 0.99
    assert np.allclose(ours.t[both], blender.t[both], rtol=1e-4, atol=1e-6)


def test_mesh_object_writes_the_triangles(empty_scene) -> None:
    cup = shapes.sake_cup()
    obj = scenes.mesh_object("cup", cup)
    tris = np.empty(3 * len(obj.data.polygons), dtype=np.int64)
    obj.data.polygons.foreach_get("vertices", tris)
    assert np.array_equal(tris.reshape(-1, 3), cup.faces)
    assert all(p.use_smooth for p in obj.data.polygons[:10])


def _fuzz_inputs():
    import importlib.util
    import sys
    from pathlib import Path

    tools = Path(__file__).resolve().parents[2] / "tools"
    spec = importlib.util.spec_from_file_location("urushi_tools_fuzz_inputs", tools / "fuzz_inputs.py")
    if spec.name not in sys.modules:
        module = sys.modules[spec.name] = importlib.util.module_from_spec(spec)  # its dataclasses look it up
        spec.loader.exec_module(module)
    return sys.modules[spec.name]


def _read(reader, path):
    try:
        return reader(path), None
    except UrushiInputError as exc:
        return None, str(exc)


@pytest.mark.parametrize("fmt", ["obj", "ply-ascii", "ply-binary"])
def test_blender_import_agrees_with_the_core_reader_on_mutations(empty_scene, tmp_path, fmt) -> None:
    """The fuzzer's mutations of the mesh seeds: refused by both with the core reader's error, or the same mesh."""
    import random

    inputs = _fuzz_inputs()
    good = inputs.FORMATS[fmt].make(tmp_path)
    seed_bytes, outcomes = good.read_bytes(), set()
    for case in range(24):
        data, mutation = inputs.mutate(fmt, seed_bytes, random.Random(f"meshes:{fmt}:{case}"))
        path = tmp_path / f"case{case}{good.suffix}"
        path.write_bytes(data)
        core, core_error = _read(mesh_io.read_mesh, path)
        blender, blender_error = _read(meshes.import_mesh, path)
        where = f"case {case} ({mutation})"
        assert blender_error == core_error, where
        if core is not None:
            obj, mesh = blender
            cc, bc = (np.sort(m.triangles().mean(axis=1), axis=0) for m in (core, mesh))
            assert mesh.n_faces == core.n_faces and np.allclose(bc, cc, atol=1e-7), where
            bpy.data.objects.remove(obj)
        outcomes.add(core is None)
    assert outcomes == {True, False}  # the seeds give both outcomes: the test compares both paths
