"""Atomic writes: success replaces the file, failure leaves the old one and no temporary file."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from urushi.core.util.atomic import atomic_path, write_text_atomic
from urushi.core.util.errors import UrushiInputError


def test_success_replaces(tmp_path: Path) -> None:
    target = tmp_path / "out.json"
    target.write_text("old")
    write_text_atomic(target, "new")
    assert target.read_text() == "new"
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's private 0600
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


def test_failure_keeps_old_file_and_leaves_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "out.exr"
    target.write_text("precious")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            assert tmp.suffix == ".exr" and tmp.parent.parent == tmp_path and not tmp.exists()
            tmp.write_text("half written")
            raise RuntimeError("writer crashed")
    assert target.read_text() == "precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.exr"]


def test_missing_folder_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(UrushiInputError, match="does not exist"):
        write_text_atomic(tmp_path / "nope" / "x.txt", "x")


def test_side_files_of_the_writer_are_not_left_behind(tmp_path: Path) -> None:
    """Blender's save writes a .blend1 backup when the target exists: it must not leak."""
    target = tmp_path / "scene.blend"
    with atomic_path(target) as tmp:
        tmp.write_text("v1")
        tmp.with_suffix(".blend1").write_text("backup")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.blend"]
