"""The suite's process trees end on timeout and on failure (issue 15: a GUI Blender outlived a
failed run by 25 minutes). Runs without the chroot: a shell that leaves a grandchild behind."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from .conftest import run_process_group


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    stat = Path(f"/proc/{pid}/stat")
    return stat.exists() and stat.read_text().split()[2] != "Z"


def _grandchild_pid(tmp_path: Path) -> int:
    deadline = time.monotonic() + 10
    while not (tmp_path / "pid").exists() or not (tmp_path / "pid").read_text().strip():
        assert time.monotonic() < deadline
        time.sleep(0.02)
    return int((tmp_path / "pid").read_text())


def test_a_timed_out_tree_is_killed_to_the_last_grandchild(tmp_path: Path) -> None:
    script = f"sleep 300 & echo $! > {tmp_path}/pid; wait"
    with pytest.raises(pytest.fail.Exception, match="timed out after 1 s"):
        run_process_group(["bash", "-c", script], timeout=1.0)
    pid = _grandchild_pid(tmp_path)
    time.sleep(0.1)
    assert not _alive(pid), "the grandchild outlived the timeout"


def test_a_finished_command_leaves_no_background_process(tmp_path: Path) -> None:
    """A command that exits (e.g. a failing blender run) while a child it started still runs."""
    done = run_process_group(["bash", "-c", f"(sleep 300 >/dev/null 2>&1 & echo $! > {tmp_path}/pid); exit 3"], timeout=30)
    assert done.returncode == 3
    pid = _grandchild_pid(tmp_path)
    time.sleep(0.1)
    assert not _alive(pid), "a background process of a finished command survived"
