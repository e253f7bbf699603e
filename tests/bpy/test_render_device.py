"""addon.render.choose_device: --device auto|cpu|gpu (the CPU is the default; no GPU on the test machine)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

import bpy  # noqa: E402  (required: tests/bpy fail loudly without it)

from urushi.addon import render, scenes  # noqa: E402
from urushi.core.capture import description as capture, simulation_plan as sp  # noqa: E402
from urushi.core.util.errors import UrushiInputError  # noqa: E402


@pytest.fixture()
def cpu_after():
    yield
    render.choose_device("cpu")


def test_auto_uses_a_gpu_only_where_cycles_lists_one(empty_scene, cpu_after) -> None:
    backend, names = render.gpus()
    auto = render.choose_device("auto")
    assert auto.device == ("GPU" if names else "CPU") and auto.backend == backend and auto.gpus == names
    scene = scenes.capture_scene()
    scenes.build_capture_scene(scene, capture.preset("flat").replace(width=8, height=8))
    render.apply_plan(scene, sp.make_plan(capture.preset("flat"), concave=False))
    assert scene.cycles.device == auto.device
    if names:
        assert render.choose_device("gpu").device == "GPU"
    else:
        with pytest.raises(UrushiInputError, match="--device gpu: Cycles finds no GPU here"):
            render.choose_device("gpu")
    assert render.choose_device("cpu") == render.RenderDevice("cpu", "CPU", "NONE", ())
    assert render.current_device() == "CPU"


def test_cli_reports_the_device_and_refuses_a_missing_gpu(tmp_path) -> None:
    backend, names = render.gpus()
    # This process's bpy set OCIO, which a child's bpy then reports on stderr; a user's shell has none.
    env = {k: v for k, v in os.environ.items() if k != "OCIO"}
    cmd = [sys.executable, "-m", "urushi", "scene", "--preset", "flat", "--width", "8", "--height", "8", "--json"]
    auto = subprocess.run([*cmd, "--device", "auto", "-o", str(tmp_path / "a.blend")], capture_output=True, text=True,
                          timeout=300, env=env)
    assert auto.returncode == 0, auto.stderr
    assert json.loads(auto.stdout)["device"]["device"] == ("GPU" if names else "CPU")
    assert "CUEW" not in auto.stderr and "HIPEW" not in auto.stderr  # Cycles' driver probing stays quiet
    if names:
        return
    gpu = subprocess.run([*cmd[:-1], "--device", "gpu", "-o", str(tmp_path / "g.blend")], capture_output=True,
                         text=True, timeout=300, env=env)
    assert gpu.returncode == 2
    errors = [line for line in gpu.stderr.splitlines() if not line.startswith("[")]
    assert len(errors) == 1, gpu.stderr
    assert errors[0].startswith("urushi: error: --device gpu: Cycles finds no GPU")
    assert not (tmp_path / "g.blend").exists()
