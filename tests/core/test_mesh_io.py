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


# --------------------------------------------------------------------------- winding and file normals (issue 21)

def _bowl(n: int = 24) -> mesh_io.Mesh:
    """An open hemispherical bowl (radius 20 mm, rim at z = 20 mm), its inside facing +Z (the camera)."""
    theta = np.linspace(0.0, np.pi / 2, n // 2)
    return shapes.revolve(0.02 * np.sin(theta), 0.02 * (1 - np.cos(theta)), n, name="bowl")


def _write_obj_with_normals(mesh: mesh_io.Mesh, normals: np.ndarray, path, faces=None) -> None:
    faces = mesh.faces if faces is None else faces
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.vertices * 1e3]
    lines += [f"vn {x:.9g} {y:.9g} {z:.9g}" for x, y, z in normals]
    lines += [f"f {a + 1}//{a + 1} {b + 1}//{b + 1} {c + 1}//{c + 1}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")


def _up_fraction(mesh: mesh_io.Mesh) -> float:
    return float(np.mean(mesh.face_normals()[:, 2] > 0))


def test_bowl_inside_faces_the_camera() -> None:
    bowl = _bowl()
    assert _up_fraction(bowl) > 0.99            # the fixture itself: inside (concave side) up


def test_obj_winding_follows_the_files_normals_and_says_so(tmp_path) -> None:
    bowl = _bowl()
    inward = np.array([0.0, 0.0, 0.02]) - bowl.vertices          # towards the bowl's centre: the visible side
    reversed_faces = bowl.faces[:, [0, 2, 1]]
    _write_obj_with_normals(bowl, inward, tmp_path / "bowl.obj", reversed_faces)
    back = mesh_io.read_mesh(tmp_path / "bowl.obj")
    assert _up_fraction(back) > 0.99
    assert len(back.notes) == 1 and "disagree with the face winding" in back.notes[0] and "100.0 %" in back.notes[0]
    # Agreeing normals: nothing changed, nothing said.
    _write_obj_with_normals(bowl, inward, tmp_path / "good.obj")
    good = mesh_io.read_mesh(tmp_path / "good.obj")
    assert np.array_equal(good.faces, bowl.faces) and good.notes == ()


def test_ply_vertex_normals_are_used(tmp_path) -> None:
    bowl = _bowl()
    flipped = mesh_io.Mesh(bowl.vertices, bowl.faces[:, [0, 2, 1]], "bowl")
    inward = np.array([0.0, 0.0, 0.02]) - bowl.vertices
    path = mesh_io.write_ply(flipped, tmp_path / "bowl.ply", binary=False)
    text = path.read_text().replace("property double z\n", "property double z\nproperty double nx\n"
                                    "property double ny\nproperty double nz\n")
    head, body = text.split("end_header\n")
    rows = body.splitlines()
    rows[:bowl.n_vertices] = [f"{r} {x:.9g} {y:.9g} {z:.9g}" for r, (x, y, z) in zip(rows[:bowl.n_vertices], inward)]
    path.write_text(head + "end_header\n" + "\n".join(rows) + "\n")
    back = mesh_io.read_mesh(path)
    assert _up_fraction(back) > 0.99 and "disagree" in back.notes[0]


def test_without_normals_the_winding_is_made_consistent(tmp_path) -> None:
    # An open bowl written reversed: turned towards the camera (+Z), with a note.
    bowl = _bowl()
    mesh_io.write_obj(mesh_io.Mesh(bowl.vertices, bowl.faces[:, [0, 2, 1]], "bowl"), tmp_path / "rev.obj")
    back = mesh_io.read_mesh(tmp_path / "rev.obj")
    assert _up_fraction(back) > 0.99 and "towards +Z" in back.notes[0]
    # A closed sphere with a third of its faces flipped at random: consistent and outwards again.
    sphere = shapes.sphere(0.02, 12, 24)
    faces = sphere.faces.copy()
    pick = np.random.default_rng(3).random(len(faces)) < 0.33
    faces[pick] = faces[pick][:, [0, 2, 1]]
    mesh_io.write_obj(mesh_io.Mesh(sphere.vertices, faces, "s"), tmp_path / "mixed.obj")
    fixed = mesh_io.read_mesh(tmp_path / "mixed.obj")
    assert np.array_equal(fixed.faces, sphere.faces)
    assert f"{int(pick.sum())} of {len(faces)} faces were rewound" in fixed.notes[0] and "outwards" in fixed.notes[0]
    assert _signed_volume(fixed) > 0
