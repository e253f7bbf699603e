"""bpy integration tests: the real Blender as a Python module (5.2 in .venv, 4.2 in .venv-42)."""

from __future__ import annotations

import pytest

try:  # a required dependency: missing bpy is a broken setup, never a skip
    import bpy
except ImportError as exc:
    raise ImportError("tests/bpy needs Blender's bpy module: run them with `make test` (.venv / .venv-42)") from exc


@pytest.fixture()
def empty_scene():
    """A factory-fresh empty file, so tests never see each other's data."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    yield bpy.context.scene


@pytest.fixture()
def registered(empty_scene):
    """Urushi registered for one test, unregistered afterwards."""
    import urushi

    urushi.register()
    try:
        yield urushi
    finally:
        urushi.unregister()


# bpy 4.2 as a Python module segfaults while Python finalizes when a bpy class with methods was
# registered in the process (reproduced with a bare PropertyGroup that has one method, nothing of
# Urushi's: `register_class(A); unregister_class(A)`, then exit). pytest has reported everything by
# pytest_unconfigure, so the process ends there with pytest's own exit status instead of the crash.
_EXIT: dict[str, int] = {}


def pytest_sessionfinish(session, exitstatus) -> None:
    _EXIT["status"] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config) -> None:
    import os
    import sys

    if "status" in _EXIT and bpy.app.version < (4, 3, 0):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_EXIT["status"])
