"""core.capture.mesh_io and core.synthetic.shapes: OBJ/PLY readers and writers, units, errors, shapes."""

from __future__ import annotations

import numpy as np
import pytest

from urushi.core.capture import mesh_io
from urushi.core.util.errors import UrushiInputError
from urushi.core.synthetic import shapes


def _signed_volume(mesh: mesh_io.Mesh) -> float:
    t = mesh.triangles()
    return float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6)


@pytest.mark.parametrize("suffix, binary", [(".obj", False), (".ply", True), (".ply", False)])
def test_round_trip_in_millimetres(tmp_path, suffix, binary) -> None:
    mesh = shapes.sphere(0.04, 12, 24)
    path = tmp_path / f"s{suffix}"
    if suffix == ".ply":
        mesh_io.write_ply(mesh, path, binary=binary)
    else:
        shapes.write(mesh, path)
    back = mesh_io.read_mesh(path)  # default units: mm
    assert back.n_faces == mesh.n_faces
    assert np.allclose(back.vertices, mesh.vertices, atol=1e-9)
    assert np.array_equal(back.faces, mesh.faces)
    assert np.abs(back.vertices).max() == pytest.approx(0.04, rel=1e-6)
    metres = mesh_io.read_mesh(path, units="m")
    assert np.abs(metres.vertices).max() == pytest.approx(40.0, rel=1e-6)


def test_obj_polygons_negative_indices_and_slashes(tmp_path) -> None:
    path = tmp_path / "quad.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1 4//1\nf -4 -3 -1\n")
    mesh = mesh_io.read_obj(path, units="m")
    assert mesh.n_faces == 3
    assert np.array_equal(mesh.faces[:2], [[0, 1, 2], [0, 2, 3]])
    assert np.array_equal(mesh.faces[2], [0, 1, 3])
    assert np.allclose(mesh.face_normals()[:2], [0, 0, 1])


@pytest.mark.parametrize("text, words", [
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n", "face indices"),
    ("v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "NaN"),
    ("f 1 2 3\n", "no vertices"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "at least 3"),
])
def test_obj_errors_are_clear(tmp_path, text, words) -> None:
    path = tmp_path / "bad.obj"
    path.write_text(text)
    with pytest.raises(UrushiInputError, match=words):
        mesh_io.read_obj(path)


def test_ply_errors_and_unknown_formats(tmp_path) -> None:
    big = tmp_path / "big.ply"
    big.write_bytes(b"ply\nformat binary_big_endian 1.0\nelement vertex 0\nend_header\n")
    with pytest.raises(UrushiInputError, match="not supported"):
        mesh_io.read_ply(big)
    short = tmp_path / "short.ply"
    short.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                      b"property float y\nproperty float z\nend_header\n\x00\x00")
    with pytest.raises(UrushiInputError, match="truncated"):
        mesh_io.read_ply(short)
    stl = tmp_path / "x.stl"
    stl.write_text("solid x\n")
    with pytest.raises(UrushiInputError, match="unknown mesh format"):
        mesh_io.read_mesh(stl)
    with pytest.raises(UrushiInputError, match="not found"):
        mesh_io.read_mesh(tmp_path / "missing.obj")
    with pytest.raises(UrushiInputError, match="unknown mesh units"):
        mesh_io.read_mesh(big, units="inch")


def test_shapes_are_outward_and_have_the_right_size() -> None:
    s = shapes.sphere(0.04, 48, 96)
    assert _signed_volume(s) == pytest.approx(4 / 3 * np.pi * 0.04 ** 3, rel=5e-3)
    c = shapes.cylinder(0.03, 0.1, 128, 4)
    centres = c.triangles().mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", c.face_normals(), centres * [1, 0, 1]) > 0)
    g = shapes.grooved_plate()
    assert np.all(g.face_normals()[:, 2] > 0)        # a height field seen from +Z
    cup = shapes.sake_cup()
    assert _signed_volume(cup) > 0                     # closed and outward
    lo, hi = cup.bounds()
    assert hi[0] == pytest.approx(0.04) and lo[2] == pytest.approx(-0.002)


def test_ray_hits_against_a_known_triangle() -> None:
    tri = mesh_io.make_mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    hit, t = mesh_io.ray_hits(tri, [[0.2, 0.2, 1.0], [2.0, 2.0, 1.0]], [[0, 0, -2.0], [0, 0, -1.0]])
    assert hit.tolist() == [True, False]
    assert t[0] == pytest.approx(0.5)
