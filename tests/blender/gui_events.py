"""Startup script of the event-simulation GUI session (tests/blender/test_blender_gui_events.py): the
F3 key, an Asset Browser drag and a File Browser drag sent through Blender's own event queue.

    blender --enable-event-simulate -p 0 0 W H START.blend \
        --python tests/blender/gui_events.py -- OUT_DIR SAMPLES.json

Under Xvfb, xdotool's F3 never reaches Blender and an xdotool drag never starts Blender's drag
(gui_session.py runs the operators those gestures start instead). With ``--enable-event-simulate``
``Window.event_simulate`` puts events into the window's queue, so they take the path a user's do:
the key map opens menu search, the popup takes the letters, the file list starts the drag and the
viewport's drop box runs the drop (an asset's, or a FileHandler's for a file). Blender then
ignores real input. The checks run from a timer and yield between events, so the event loop
handles each one; the result goes to ``OUT_DIR/events.json``. Exceptions are printed with their
traceback.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
import traceback
from pathlib import Path

import bpy

ARGS = sys.argv[sys.argv.index("--") + 1:]
OUT = Path(ARGS[0])
SAMPLES = json.loads(Path(ARGS[1]).read_text(encoding="utf-8"))
LOG: dict = {"errors": []}
#: Longest wait for a simulated gesture's effect (the event loop runs slowly under load).
EFFECT_TIMEOUT_S = 60.0
#: Seconds between simulated events: each is handled (and the popup redrawn) before the next.
EVENT_GAP_S = 0.05
TYPED = "Load Paper Presets"
DROP_ASSET = "Urushi sake cup"
#: Where the one tile left by a browser's search lies: this far (px) in from the top left corner
#: of the browser's main region (tiles are ~96 px at the factory UI scale).
TILE_INSET_PX = 60
T0 = time.monotonic()


def say(msg: str) -> None:
    print(f"urushi-events: {time.monotonic() - T0:6.1f} s  {msg}", flush=True)


def screenshot(name: str) -> None:
    """The X screen to ``OUT_DIR/name.png`` (xwd: Blender's own screenshot is black under Xvfb)."""
    xwd = OUT / f"{name}.xwd"
    subprocess.run(["xwd", "-root", "-silent", "-out", str(xwd)], check=True)
    subprocess.run(["convert", f"xwd:{xwd}", f"png:{xwd.with_suffix('.png')}"], check=True)
    xwd.unlink()


def window() -> bpy.types.Window:
    return bpy.context.window_manager.windows[0]


def area_of(kind: str, ui_type: str | None = None) -> bpy.types.Area:
    return next(a for a in window().screen.areas if a.type == kind and (ui_type is None or a.ui_type == ui_type))


def main_region(area: bpy.types.Area) -> bpy.types.Region:
    return next(r for r in area.regions if r.type == "WINDOW")


#: Where the simulated pointer is (window pixels): every event carries it, a key press too
#: (one at the default (0, 0) is handled by the area in the bottom left corner).
POINTER = [0, 0]


def event(type: str, value: str = "NOTHING", **kw):
    """One simulated event at the pointer, then a pause for the event loop (a generator step)."""
    POINTER[:] = kw.pop("x", POINTER[0]), kw.pop("y", POINTER[1])
    window().event_simulate(type=type, value=value, x=POINTER[0], y=POINTER[1], **kw)
    yield EVENT_GAP_S


def press(type: str, **kw):
    yield from event(type, "PRESS", **kw)
    kw.pop("unicode", None)   # a release carries no character (event_simulate refuses one)
    yield from event(type, "RELEASE", **kw)


def move_to(x: int, y: int, steps: int = 1, start: tuple[int, int] | None = None):
    """The pointer to window pixel (x, y) (origin bottom left), in ``steps`` moves from ``start``."""
    x0, y0 = start or (x, y)
    for k in range(1, steps + 1):
        yield from event("MOUSEMOVE", x=round(x0 + (x - x0) * k / steps), y=round(y0 + (y - y0) * k / steps))


def type_text(text: str):
    """Letters as key presses carrying their character (what a keyboard sends a text field)."""
    for ch in text:
        key = "SPACE" if ch == " " else ch.upper()
        yield from press(key, unicode=ch, shift=ch.isupper())


def library() -> list[str]:
    return [item.name for item in bpy.context.scene.urushi.library]


def wait_for(check, what: str):
    t0 = time.monotonic()
    while not check():
        if time.monotonic() - t0 > EFFECT_TIMEOUT_S:
            raise RuntimeError(f"{what}: nothing after {EFFECT_TIMEOUT_S:.0f} s")
        yield 0.5
    say(f"{what} after {time.monotonic() - t0:.1f} s")


def menu_search():
    """F3 over the viewport, "Load Paper Presets" typed, Enter: the emptied library fills."""
    bpy.context.scene.urushi.library.clear()
    view = area_of("VIEW_3D")
    yield from move_to(view.x + view.width // 2, view.y + view.height // 2)
    yield from press("F3")
    yield 1.0
    yield from type_text(TYPED)
    yield 2.0
    screenshot("menu_search")
    yield from press("RET")
    yield from wait_for(lambda: bool(library()), "library filled by menu search")
    LOG["search"] = {"typed": TYPED, "library": library()}
    say(f"menu search: {LOG['search']}")


def _cube_pixel(view: bpy.types.Area) -> tuple[int, int]:
    from bpy_extras import view3d_utils

    region = main_region(view)
    cube = bpy.context.scene.objects["Cube"]
    x, y = view3d_utils.location_3d_to_region_2d(region, view.spaces.active.region_3d, cube.matrix_world.translation)
    return region.x + int(x), region.y + int(y)


#: The area split off the viewport by asset_drag (file_drag shows a File Browser there).
BROWSER: list[bpy.types.Area] = []


def first_tile(region: bpy.types.Region) -> tuple[int, int]:
    return region.x + TILE_INSET_PX, region.y + region.height - TILE_INSET_PX


def drag(source: tuple[int, int], target: tuple[int, int], name: str):
    """LEFTMOUSE pressed at ``source``, a few moves past the drag threshold, on to ``target``, released."""
    yield from move_to(*source)
    yield 0.5
    yield from event("LEFTMOUSE", "PRESS")
    lift = (source[0] + 20, source[1] + 20)
    yield from move_to(*lift, steps=4, start=source)
    yield from move_to(*target, steps=12, start=lift)
    yield 0.5
    screenshot(name)
    yield from event("LEFTMOUSE", "RELEASE")


def asset_drag():
    """Publish as Assets, an Asset Browser on the published library filtered to the sake cup, then a
    LEFTMOUSE press on its tile, moves onto the Cube and the release: the Cube gets the asset."""
    if not library():
        with bpy.context.temp_override(window=window(), area=area_of("VIEW_3D")):
            bpy.ops.urushi.library_load_presets()
    out = OUT / "assets" / "Urushi Measured.blend"
    out.parent.mkdir(exist_ok=True)
    with bpy.context.temp_override(window=window(), area=area_of("VIEW_3D")):
        LOG["publish"] = sorted(bpy.ops.urushi.library_publish(filepath=str(out)))
    view = area_of("VIEW_3D")
    areas_before = {a.as_pointer() for a in window().screen.areas}
    with bpy.context.temp_override(window=window(), area=view, region=main_region(view)):
        bpy.ops.screen.area_split(direction="HORIZONTAL", factor=0.4)
    browser = next(a for a in window().screen.areas if a.as_pointer() not in areas_before)
    browser.ui_type = "ASSETS"
    BROWSER.append(browser)
    yield from wait_for(lambda: browser.spaces.active.params is not None, "asset browser parameters")
    params = browser.spaces.active.params
    # Publish registered the folder; in a user folder that already has an "Urushi Measured" (the main
    # GUI session's, saved with the preferences) it is "Urushi Measured.001".
    LOG["library"] = next(lib.name for lib in bpy.context.preferences.filepaths.asset_libraries
                          if Path(bpy.path.abspath(lib.path)).resolve() == out.parent.resolve())
    params.asset_library_reference = LOG["library"]
    params.filter_search = "sake"
    yield 6.0   # listed and indexed in a worker thread
    view = area_of("VIEW_3D")
    region = main_region(browser)
    tile = first_tile(region)
    target = _cube_pixel(view)
    say(f"drag from {tile} (browser region {region.x},{region.y} {region.width}x{region.height}) to {target}")
    cube = bpy.context.scene.objects["Cube"]
    slots = lambda: [s.material.name if s.material else None for s in cube.material_slots]  # noqa: E731
    before = slots()
    yield from drag(tile, target, "asset_drag")
    yield from wait_for(lambda: any(n and n.startswith(DROP_ASSET) for n in slots()), "asset dropped on the Cube")
    material = next(s.material for s in cube.material_slots if s.material and s.material.name.startswith(DROP_ASSET))
    LOG["drag"] = {"before": before, "slots": slots(), "material": material.name, "R": material["urushi"]["R"],
                   "m": material["urushi"]["m"]}
    say(f"asset drag: {LOG['drag']}")


def file_drag():
    """A File Browser on the samples' folder filtered to the .x3p scan; its row dragged onto the
    viewport: the height-map FileHandler starts Measure Roughness with the file (a modal job)."""
    path = Path(SAMPLES["x3p"])
    if not BROWSER:
        raise RuntimeError("no browser area: the asset drag did not get that far")
    browser = BROWSER[0]
    browser.ui_type = "FILES"
    yield from wait_for(lambda: browser.spaces.active.params is not None, "file browser parameters")
    params = browser.spaces.active.params
    params.directory = str(path.parent).encode()
    params.filter_search = path.name
    params.display_type = "THUMBNAIL"
    bpy.context.scene.urushi.roughness.sample_name = "dragged scan"
    yield 3.0
    region, view = main_region(browser), area_of("VIEW_3D")
    yield from drag(first_tile(region), _cube_pixel(view), "file_drag")
    measure = bpy.types.URUSHI_OT_measure_roughness
    props = bpy.context.scene.urushi.roughness
    yield from wait_for(lambda: props.filepath == str(path), "the dragged file in Measure Roughness")

    def ended() -> bool:   # greyed while its job runs
        with bpy.context.temp_override(window=window(), area=view, region=main_region(view)):
            return bpy.ops.urushi.measure_roughness.poll()

    yield from wait_for(ended, "Measure Roughness of the dragged file ended")
    item = next((i for i in bpy.context.scene.urushi.library if i.name == props.sample_name), None)
    LOG["file_drag"] = {"filepath": props.filepath, "R": props.R, "end": measure.last_end,
                        "library_R": item.R if item is not None else None}
    say(f"file drag: {LOG['file_drag']}")


def session():
    yield 5.0   # the window is drawn
    bpy.context.scene.render.engine = "CYCLES"   # previews render in a job, not EEVEE on the main thread
    cube = bpy.context.scene.objects["Cube"]
    cube.select_set(True)
    bpy.context.view_layer.objects.active = cube
    for name, check in (("search", menu_search), ("drag", asset_drag), ("file_drag", file_drag)):
        try:
            yield from check()
        except Exception:   # log it and go on with the next check
            traceback.print_exc()
            LOG["errors"].append(f"{name}: " + traceback.format_exc().strip().splitlines()[-1])


_RUN = session()


def tick():
    try:
        return next(_RUN)
    except StopIteration:
        pass
    except Exception:
        traceback.print_exc()
        LOG["errors"].append(traceback.format_exc(limit=1).strip().splitlines()[-1])
    LOG["ok"] = not LOG["errors"]
    (OUT / "events.json").write_text(json.dumps(LOG, indent=1), encoding="utf-8")
    say("done" if LOG["ok"] else f"failed: {LOG['errors']}")
    bpy.ops.wm.quit_blender()
    return None


OUT.mkdir(parents=True, exist_ok=True)
bpy.app.timers.register(tick, first_interval=1.0, persistent=True)
