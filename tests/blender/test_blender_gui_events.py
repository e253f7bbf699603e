"""The F3 key, an Asset Browser drag and a File Browser drag in a real Blender window, through
Blender's own event simulation (``--enable-event-simulate``; tests/blender/gui_events.py sends the
events).

The main GUI session (test_blender_gui.py) sends its keys with xdotool, which cannot send F3 or
start a drag under Xvfb; here the events go into Blender's queue and take a user's path.
The screen with the search popup and during each drag goes to out/screenshots/events_*.png.
"""

from __future__ import annotations

import json
import shutil

import pytest

from urushi.core.calibration.regression import PAPER

from .conftest import ROOT, RealBlender, bad_log_lines
from .test_blender_gui import SCREEN, SHOTS


@pytest.fixture(scope="module")
def events(blender: RealBlender, samples: dict, tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("gui-events")
    spec = out / "samples.json"
    spec.write_text(json.dumps({"x3p": str(samples["x3p"])}), encoding="utf-8")
    start = out / "start.blend"
    blender.blender("-b", "--factory-startup", "--python-expr",
                    f"import bpy; bpy.ops.wm.save_as_mainfile(filepath={str(start)!r})")
    width, height = SCREEN
    proc = blender.run(["xvfb-run", "-a", "-s", f"-screen 0 {width}x{height}x24", "blender", "-noaudio",
                        "--enable-event-simulate", "-p", "0", "0", str(width), str(height), start,
                        "--python", ROOT / "tests" / "blender" / "gui_events.py", "--", out, spec], timeout=600)
    log = proc.stdout + proc.stderr
    (out / "blender.log").write_text(log, encoding="utf-8")
    result = json.loads((out / "events.json").read_text(encoding="utf-8")) if (out / "events.json").exists() else {}
    SHOTS.mkdir(parents=True, exist_ok=True)   # beside the main session's (test_blender_gui.py clears it)
    for png in out.glob("*.png"):
        shutil.copy2(png, SHOTS / f"events_{png.name}")
    return {"proc": proc, "log": log, "result": result}


def test_event_session_ran_cleanly(events: dict) -> None:
    assert events["result"].get("ok"), (events["result"], events["log"][-4000:])
    assert events["proc"].returncode == 0, events["log"][-4000:]
    bad = bad_log_lines(events["log"])
    assert not bad, "\n".join(bad) + "\n\n" + events["log"][-6000:]


def test_f3_finds_and_runs_load_paper_presets(events: dict) -> None:
    """F3 over the viewport, "Load Paper Presets" typed letter by letter, Enter: the emptied
    library holds the paper's eight samples (gui_events.menu_search)."""
    search = events["result"].get("search")
    assert search is not None, events["log"][-4000:]
    assert "sake cup" in search["library"] and len(search["library"]) == 8, search


def test_an_asset_dragged_from_the_asset_browser_onto_the_cube_applies_it(events: dict) -> None:
    """LEFTMOUSE pressed on the sake cup's tile in the Asset Browser, moved onto the Cube, released:
    the Cube gets the asset with its provenance (gui_events.asset_drag)."""
    drag = events["result"].get("drag")
    assert drag is not None, events["log"][-4000:]
    assert events["result"]["library"].startswith("Urushi Measured"), events["result"]
    assert drag["material"] in drag["slots"] and drag["material"] not in drag["before"], drag
    # The sake cup preset has R only (0.256): its m is the paper's eq. 13 at that R (float32 in Blender).
    assert drag["R"] == pytest.approx(0.256) and drag["m"] == pytest.approx(PAPER.predict_m(0.256).m, rel=1e-5), drag


def test_a_height_map_dragged_from_the_file_browser_onto_the_viewport_is_measured(events: dict, samples: dict) -> None:
    """The .x3p's tile in a File Browser dragged onto the viewport: the height-map FileHandler's drop
    box starts Measure Roughness with the file (pitch and units from it); R is the surface's exact R
    within 1 % (gui_events.file_drag)."""
    drop = events["result"].get("file_drag")
    assert drop is not None, events["log"][-4000:]
    assert drop["filepath"] == str(samples["x3p"]) and drop["end"] == "finished", drop
    assert drop["R"] == pytest.approx(samples["R_exact"], rel=0.01) and drop["library_R"] == pytest.approx(drop["R"])
