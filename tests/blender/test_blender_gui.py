"""The Urushi UI in a real Blender window (Xvfb, software GL): the workflow through the operators,
a screenshot of each panel state in out/screenshots/, and a clean log.

tests/blender/gui_session.py drives the session; this test starts it under ``xvfb-run`` inside
the tree and checks what it left behind. Screenshots are full screens (SCREEN); the ones in
docs/screenshots/ are crops of them.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

from .conftest import CURVED_M, ROOT, RealBlender, bad_log_lines

SCREEN = (1280, 2800)
SHOTS = ROOT / "out" / "screenshots"
#: Steps of gui_session.WORKFLOW (each leaves one screenshot).
WORKFLOW_STEPS = 11
#: Screenshots of the checks before the workflow (gui_session.menu_search: the search popup).
CHECK_SHOTS = 1
#: Operators of gui_session.UNDO_CHECKS: each run once more, then Edit > Undo and Redo.
UNDO_OPS = ("measure_roughness", "create_material", "build_capture_scene", "library_load_presets", "library_add",
            "fit_flat", "calibrate", "merge_hdr", "library_apply", "library_duplicate", "library_remove")
#: gui_session.UNDO_TAG lines of the log: one JSON object per undo check.
UNDO_LINE = re.compile(r"^urushi-undo: (\{.*\})$", re.M)


@pytest.fixture(scope="module")
def session(blender: RealBlender, samples: dict, tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("gui")
    spec = out / "samples.json"
    spec.write_text(json.dumps({k: [str(p) for p in v] if isinstance(v, list) else str(v)
                                for k, v in samples.items()}), encoding="utf-8")
    start = out / "start.blend"
    blender.blender("-b", "--factory-startup", "--python-expr",
                    f"import bpy; bpy.ops.wm.save_as_mainfile(filepath={str(start)!r})")
    width, height = SCREEN
    proc = blender.run(["xvfb-run", "-a", "-s", f"-screen 0 {width}x{height}x24", "blender", "-noaudio",
                        "-p", "0", "0", str(width), str(height), start,
                        "--python", ROOT / "tests" / "blender" / "gui_session.py", "--", out, spec],
                       timeout=900)
    log = proc.stdout + proc.stderr
    (out / "blender.log").write_text(log, encoding="utf-8")
    result = json.loads((out / "session.json").read_text(encoding="utf-8")) if (out / "session.json").exists() \
        else {}
    if SHOTS.exists():
        shutil.rmtree(SHOTS)
    SHOTS.mkdir(parents=True)
    for png in out.glob("*.png"):
        shutil.copy2(png, SHOTS / png.name)
    shutil.copy2(out / "blender.log", SHOTS / "blender.log")
    return {"proc": proc, "log": log, "result": result, "out": out}


def test_session_ran_to_the_end(session: dict) -> None:
    assert session["result"].get("ok"), (session["result"], session["log"][-4000:])
    assert session["proc"].returncode == 0, session["log"][-4000:]


def test_log_has_no_python_error(session: dict) -> None:
    bad = bad_log_lines(session["log"])
    assert not bad, "\n".join(bad) + "\n\n" + session["log"][-6000:]


def test_every_workflow_step_that_exists_ran(session: dict) -> None:
    result = session["result"]
    # Operators that exist today must have run (the skipped ones are listed in the log).
    assert {"measure_roughness", "merge_hdr", "fit_flat", "calibrate", "create_material", "library_apply",
            "build_capture_scene", "fit_curved", "library_publish", "open_image"} <= {s["op"] for s in result["steps"]}
    assert all(s["result"] == ["FINISHED"] for s in result["steps"]), result["steps"]
    (curved,) = [s for s in result["steps"] if s["op"] == "fit_curved"]
    assert curved["m"] == pytest.approx(CURVED_M, rel=0.03), curved


def test_a_screenshot_of_each_panel_state(session: dict) -> None:
    from PIL import Image

    names = session["result"]["screenshots"]
    assert names[0] == "01_urushi_tab.png" and len(names) == 1 + CHECK_SHOTS + WORKFLOW_STEPS - len(session["result"]["skipped"])
    previous = None
    for name in names:
        with Image.open(SHOTS / name) as im:
            assert im.size == SCREEN
            pixels = im.convert("RGB").tobytes()
        assert len(set(pixels[::997])) > 8, f"{name} is (nearly) uniform"
        assert pixels != previous, f"{name} shows no change from the screenshot before it"
        previous = pixels


def test_asset_browser_shows_the_published_library_and_a_drop_assigns_the_asset(session: dict) -> None:
    """Publish as Assets, the Asset Browser on "Urushi Measured" for 6 s (Blender 5.2.2's indexer
    segfaulted here on NaN metadata), then the Asset Browser's drop operator with the pointer over
    the Cube: the Cube gets the sake cup, provenance included (gui_session.asset_browser)."""
    assets = session["result"].get("assets")
    assert assets is not None, session["log"][-4000:]
    assert assets["library"] == "Urushi Measured" and assets["drop"] == ["FINISHED"], assets
    assert assets["material"] in assets["slots"], assets
    # The sake cup has R only (0.256): m by eq. 13 through the calibration step's fit.
    assert assets["R"] == pytest.approx(0.256) and assets["m"] == pytest.approx(
        assets["c0"] + assets["c1"] * assets["R"], rel=1e-5), assets


def test_a_height_map_dropped_on_the_viewport_is_measured(session: dict, samples: dict) -> None:
    """wm.drop_import_file (Blender's handler of a file dropped from the desktop) with a .x3p over the
    viewport starts Measure Roughness with that file; its pitch and units come from the file
    (gui_session.drop_height_map; a drag inside Blender: test_blender_gui_events.py; XDND is not simulated)."""
    drop = session["result"].get("drop")
    assert drop is not None, session["log"][-4000:]
    assert drop["filepath"] == str(samples["x3p"]) and drop["end"] == "finished", drop
    assert drop["R"] == pytest.approx(samples["R_exact"], rel=0.01) and drop["library_R"] == pytest.approx(drop["R"])


def test_menu_search_finds_and_runs_an_operator(session: dict) -> None:
    """Menu search (F3's wm.search_menu), "Load Paper Presets" typed, Enter (xdotool): the emptied
    library holds the paper's samples (gui_session.menu_search; the F3 key itself: test_blender_gui_events.py)."""
    search = session["result"].get("search")
    assert search is not None, session["log"][-4000:]
    assert "sake cup" in search["library"] and len(search["library"]) == 8, search


def test_esc_cancels_a_running_measure_roughness(session: dict) -> None:
    """Started as a drop starts it, Measure Roughness runs modal (greyed while it runs); Esc ends it
    with nothing stored: the R and the library are those from before (gui_session.esc_cancels)."""
    esc = session["result"].get("esc")
    assert esc is not None, session["log"][-4000:]
    assert esc["started"] == ["RUNNING_MODAL"] and esc["running"], esc
    assert esc["end"] == "cancelled", esc
    assert esc["R_after"] == esc["R_before"] and esc["library_after"] == esc["library_before"], esc


def test_undo_restores_the_state_before_each_operator(session: dict) -> None:
    """Undo (``ed.undo`` in the window) gives back the state before the operator (material count and
    the Cube's slots, scenes, library entries, the stored R and m, the calibration, image datablocks),
    redo the state after it."""
    checks = {c["op"]: c for c in map(json.loads, UNDO_LINE.findall(session["log"]))}
    assert set(checks) == set(UNDO_OPS), (sorted(checks), session["log"][-4000:])
    failed = {op: c for op, c in checks.items() if not c["ok"]}
    assert not failed, "undo check failed for " + ", ".join(
        f"urushi.{op}: {json.dumps(c)}" for op, c in failed.items())
