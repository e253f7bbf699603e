"""The OBJ byte scan reads the file as it is now (issue 17).

A rewrite of the same length at the same path, quicker than the file system's time stamps can
tell, must be scanned anew: nothing about a file is remembered between scans.
"""

from __future__ import annotations

from pathlib import Path

from urushi.core.capture import mesh_obj


def test_a_quick_rewrite_of_the_same_length_is_scanned_anew(tmp_path: Path) -> None:
    path = tmp_path / "m.obj"
    plain = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
    damaged = b"v 0 0 0\nv 1 0 0\nv 0 1 x\nf 1 2 3\n"  # same length, a non-number
    path.write_bytes(plain)
    assert mesh_obj.scan(path) == (3, 1, True)
    path.write_bytes(damaged)
    assert mesh_obj.scan(path) == (3, 1, False)
    path.write_bytes(plain)
    assert mesh_obj.scan(path) == (3, 1, True)


def test_the_same_bytes_scan_alike_at_each_block_size(tmp_path: Path) -> None:
    path = tmp_path / "m.obj"
    path.write_bytes(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\nf 1 2 3\n" * 50)
    results = {mesh_obj.scan(path, block) for block in (7, 64, 1 << 20)}
    assert results == {(200, 150, True)}
