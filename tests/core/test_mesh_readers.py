"""core.capture.mesh_ply / mesh_obj on hostile input (issue 15): every defect is one UrushiInputError
that names the file (and the line), refused before anything large is allocated."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from urushi.core.capture import mesh_io, mesh_obj
from urushi.core.synthetic import shapes
from urushi.core.util.errors import UrushiInputError

_HEAD = "ply\nformat {fmt} 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\nproperty float z\n" \
        "element face {nf}\nproperty list uchar int vertex_indices\nend_header\n"
_ASCII_BODY = "0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n"


def _ply(tmp_path, text: str, name: str = "m.ply"):
    path = tmp_path / name
    path.write_bytes(text.encode("latin-1"))
    return path


@pytest.mark.parametrize("head, body, words", [
    (dict(nv=10_000_000, nf=2), _ASCII_BODY, r"m\.ply:3: the header declares 10000000 vertex"),
    (dict(nv="three", nf=2), _ASCII_BODY, r"m\.ply:3: element count 'three'"),
    (dict(nv=-1, nf=2), _ASCII_BODY, r"m\.ply:3: element count '-1'"),
    (dict(nv=4, nf=2), _ASCII_BODY.replace("1 1 0", "1 x 0"), r"m\.ply:13: 'x' is not a number"),
    (dict(nv=4, nf=2), _ASCII_BODY[:-8], "fewer values than its header"),
    (dict(nv=4, nf=2), _ASCII_BODY.replace("3 1 3 2", "3 1 3 99999999999999999999999"), "whole numbers within range"),
    (dict(nv=4, nf=2), _ASCII_BODY.replace("3 1 3 2", "3 1 3 2.5"), "whole numbers within range"),
    (dict(nv=4, nf=2), _ASCII_BODY.replace("3 1 3 2", "3 1 3 7"), "face indices range"),
    (dict(nv=4, nf=2), _ASCII_BODY.replace("3 1 3 2", "nan 1 3 2"), "list length nan"),
])
def test_ascii_ply_defects_name_the_file_and_line(tmp_path, head, body, words) -> None:
    path = _ply(tmp_path, _HEAD.format(fmt="ascii", **head) + body)
    with pytest.raises(UrushiInputError, match=words):
        mesh_io.read_ply(path)


def test_ascii_ply_with_mixed_polygons_and_extra_properties(tmp_path) -> None:
    head = _HEAD.format(fmt="ascii", nv=5, nf=2).replace("property list", "property uchar flag\nproperty list")
    body = "0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 2 0\n7 4 0 1 2 3\n7 3 1 4 2\n"
    mesh = mesh_io.read_ply(_ply(tmp_path, head + body), units="m")
    assert mesh.n_faces == 3
    assert np.allclose(mesh.face_normals()[:, 2], 1.0)


def _binary(tmp_path, faces: list[list[int]], nv: int = 4, cut: int = 0, name: str = "b.ply"):
    verts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], "<f4")[:nv]
    body = verts.tobytes() + b"".join(struct.pack(f"<B{len(f)}i", len(f), *f) for f in faces)
    data = _HEAD.format(fmt="binary_little_endian", nv=nv, nf=len(faces)).encode() + body
    path = tmp_path / name
    path.write_bytes(data[:len(data) - cut])
    return path


def test_binary_ply_uniform_and_mixed_lists_read_the_same_triangles(tmp_path) -> None:
    tri = mesh_io.read_ply(_binary(tmp_path, [[0, 1, 2], [1, 3, 2]]), units="m")
    quad = mesh_io.read_ply(_binary(tmp_path, [[0, 1, 3, 2], [1, 3, 2]], name="q.ply"), units="m")
    assert tri.faces.tolist() == [[0, 1, 2], [1, 3, 2]]
    # The second triangle overlaps the quad; the winding may be changed, the triangles are the fan's.
    assert np.sort(quad.faces, axis=1).tolist() == [[0, 1, 3], [0, 2, 3], [1, 2, 3]]


@pytest.mark.parametrize("faces, cut, words", [
    ([[0, 1, 2], [1, 3, 2]], 3, "the body ends inside the face elements"),
    ([[0, 1, 3, 2], [1, 3, 2]], 5, "the body ends inside the face elements"),
    ([[0, 1, 2], [1, 3, 2]], 25, "declares 2 face elements"),
    ([[0, 1, 2], [1, 3, 9]], 0, "face indices range"),
    ([[0, 1], [1, 3]], 0, "fewer than 3 vertices"),
])
def test_binary_ply_defects(tmp_path, faces, cut, words) -> None:
    with pytest.raises(UrushiInputError, match=r"b\.ply.*" + words):
        mesh_io.read_ply(_binary(tmp_path, faces, cut=cut))


def test_a_mesh_over_the_memory_limit_is_refused_before_reading(tmp_path, monkeypatch) -> None:
    big = shapes.sphere(0.04, 64, 128)
    ply, obj = tmp_path / "s.ply", tmp_path / "s.obj"
    mesh_io.write_ply(big, ply)
    mesh_io.write_obj(big, obj)
    monkeypatch.setenv("URUSHI_MAX_MEMORY_GIB", "0.001")  # 1 MiB: the 16k-face sphere needs several
    for path in (ply, obj):
        with pytest.raises(UrushiInputError, match=f"reading the mesh {path}.*16128 faces.*URUSHI_MAX_MEMORY_GIB"):
            mesh_io.read_mesh(path)
    monkeypatch.delenv("URUSHI_MAX_MEMORY_GIB")
    assert mesh_io.read_mesh(obj).n_faces == mesh_io.read_mesh(ply).n_faces == 16128


@pytest.mark.parametrize("text, words", [
    ("v 0 0 0\nv 1 0 0\nv 0 1 zero\nf 1 2 3\n", r"bad\.obj:3: cannot read 'v 0 1 zero'"),
    ("v 0 0 0\nv 1 0 0\nv 0 1\nf 1 2 3\n", r"bad\.obj:3: `v` needs 3 coordinates"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999999\n", r"bad\.obj:4: cannot read"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", r"bad\.obj:4: vertex index 0"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n", r"bad\.obj:4: vertex index -4 .* 3 vertices"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//x 2 3\n", r"bad\.obj:4: cannot read"),
    ("v 0 0 0\nvn 0 0 one\n", r"bad\.obj:2: cannot read"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n", "face indices"),
    ("v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "NaN"),
    ("f 1 2 3\n", "no vertices"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "at least 3"),
])
def test_obj_defects_name_the_line(tmp_path, text, words) -> None:
    path = tmp_path / "bad.obj"
    path.write_text(text)
    with pytest.raises(UrushiInputError, match=words):
        mesh_io.read_obj(path)


def test_obj_records_are_counted_across_blocks_and_long_lines_refused(tmp_path) -> None:
    path = tmp_path / "c.obj"
    path.write_text("v 0 0 0\nv 1 0 0\r\nv 0 1 0\nvn 0 0 1\nf 1 2 3\nf\t1 3 2\n# f 1 2 3\nf 1 2 3 1 2\n")
    for block in (1, 2, 3, 7, 1 << 20):
        assert mesh_obj.scan(path, block=block) == (3, 5, True)  # triangles: 1 + 1 + 3
    path.write_bytes(b"v 0 0 0\n" + b"x" * (mesh_obj.MAX_LINE_BYTES + 10))
    with pytest.raises(UrushiInputError, match="longer than"):
        mesh_obj.scan(path)


@pytest.mark.parametrize("record, plain", [
    ("v 1.5e-3 -2 +3", True), ("vn 0 0 1", True), ("f 1/2/3 4//5 -1", True), ("vt 0.5 0.5", True),
    ("# v zero", True), ("o part 1", True), ("v 0 1 zero", False), ("v nan 0 0", False), ("f 1 2 3 # quad", False),
    ("vn 0 0 1,0", False), ("f 1 2 x", False), ("v 0 1", False), ("vn 0 1", False), ("f", False), ("f 1 2", False), ("fo bar", True), ("v 9758-22806 1 2", False), ("v 1.2.3 0 0", False), ("v 1e 0 0", False),
    ("v 1e5e3 0 0", False), ("v 1e-3.5 0 0", False), ("v -1.5E+2 .5 5.", True), ("f 0 1 2", False), ("f 1 2-3 4", False),
    ("f 10 20 30", True), ("v 1e305 0 0", False), ("v 1e+12 0 0", False), ("v 1e-12 2E+3 0", True), ("f -1 -2 -3", True), ("v 1 2 3 0.5 0.5 0.5", True),
])
def test_the_plain_scan_flags_records_other_readers_may_read_differently(tmp_path, record, plain) -> None:
    path = tmp_path / "p.obj"
    path.write_text(f"v 0 0 0\nv 1 0 0\n{record}\nv 0 1 0\nf 1 2 3")
    assert mesh_obj.scan(path)[2] is plain
