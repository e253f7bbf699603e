"""The Campaign panel's operators in Blender: open a campaign file, run it (inline in background
mode, modal in a window), and find its library in the scene (issue 20)."""

from __future__ import annotations

from pathlib import Path

import bpy
import numpy as np
import pytest


def _campaign(folder: Path) -> Path:
    rng = np.random.default_rng(3)
    for k in range(2):
        np.save(folder / f"s{k}.npy", rng.normal(0.0, 0.05, (24, 24)))
    path = folder / "campaign.toml"
    path.write_text('[defaults.roughness]\npitch_um = 2.0\nheight_unit = "um"\nnormals = "gradient"\n\n'
                    '[[sample]]\nname = "panel 0"\nscans = ["s0.npy"]\n\n'
                    '[[sample]]\nname = "panel 1"\nscans = ["s1.npy", "missing.npy"]\n', encoding="utf-8")
    return path


def test_open_lists_the_steps_and_refuses_a_bad_file(registered, tmp_path: Path) -> None:
    path = _campaign(tmp_path)
    with pytest.raises(RuntimeError, match=r"line 12: sample 'panel 1': scans: 'missing.npy' matches no file"):
        bpy.ops.urushi.campaign_open(filepath=str(path))  # one ERROR report naming the mistake
    path.write_text(path.read_text().replace(', "missing.npy"', ""))
    assert bpy.ops.urushi.campaign_open(filepath=str(path)) == {'FINISHED'}
    props = bpy.context.scene.urushi.campaign
    assert [(s.sample, s.kind, s.status) for s in props.steps] == [("panel 0", "roughness", "pending"),
                                                                  ("panel 1", "roughness", "pending")]
    assert props.status == "2 samples, 2 steps"


def test_run_measures_every_step_and_loads_the_library(registered, tmp_path: Path) -> None:
    path = _campaign(tmp_path)
    path.write_text(path.read_text().replace(', "missing.npy"', ""))
    props = bpy.context.scene.urushi.campaign
    props.output_dir = str(tmp_path / "out")
    assert bpy.ops.urushi.campaign_open(filepath=str(path)) == {'FINISHED'}
    before = len(bpy.context.scene.urushi.library)
    assert bpy.ops.urushi.campaign_run() == {'FINISHED'}
    assert [s.status for s in props.steps] == ["done", "done"]
    names = [s.name for s in bpy.context.scene.urushi.library]
    assert len(names) == before + 2 and {"panel 0", "panel 1"} <= set(names)
    item = next(s for s in bpy.context.scene.urushi.library if s.name == "panel 0")
    assert item.has_R and 0.0 < item.R < 1.0 and not item.has_m
    assert (tmp_path / "out" / "report.html").exists() and props.status.startswith("2 done, 0 failed")
