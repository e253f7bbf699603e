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
