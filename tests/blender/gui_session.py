"""Startup script of the GUI session (tests/blender/test_blender_gui.py): drives Urushi's operators in
a real Blender window under Xvfb and takes a screenshot of the screen after each step.

    blender -p 0 0 W H START.blend --python tests/blender/gui_session.py -- OUT_DIR SAMPLES.json

START.blend is Blender's factory scene (a file on the command line keeps the splash away).
The workflow runs from ``bpy.app.timers`` (the window must exist and draw). Each step calls one
or more ``bpy.ops.urushi.*`` operators with parameters (never a file browser); a step whose
operators are not registered is logged as skipped. A step may be a generator: it yields the
seconds to wait, e.g. while a modal operator (the curved fit) runs. Screenshots come from the X server
(``xwd -root``; Blender's own screenshot operator gives black images under Xvfb), are converted
with ImageMagick to ``OUT_DIR/NN_name.png`` and listed in ``OUT_DIR/session.json``, which the
test reads. Exceptions are printed with their traceback, so the test sees them in the log.
"""

from __future__ import annotations

import inspect
import json
import os
import subprocess
import sys
import time
import traceback
from pathlib import Path

import bpy
import numpy as np

ARGS = sys.argv[sys.argv.index("--") + 1:]
OUT = Path(ARGS[0])
SAMPLES = json.loads(Path(ARGS[1]).read_text(encoding="utf-8"))
#: Seconds after a change before the screenshot (llvmpipe redraws the window in about 1 s).
SETTLE_S = 2.0
FIRST_DRAW_TIMEOUT_S = 90.0
#: Longest wait for a material preview to finish before a step that makes a Cycles scene.
PREVIEW_TIMEOUT_S = 120.0
#: Longest wait for the modal curved fit (it takes a few seconds at 64 × 64 px).
FIT_CURVED_TIMEOUT_S = 120.0
#: How much wider (px) the viewport sidebar and the Properties editor are dragged.
SIDEBAR_EXTRA_PX, PROPERTIES_EXTRA_PX = 130, 120
LOG: dict = {"steps": [], "screenshots": [], "skipped": [], "errors": []}


T0 = time.monotonic()


def say(msg: str) -> None:
    print(f"urushi-gui: {time.monotonic() - T0:6.1f} s  {msg}", flush=True)


def xwd_pixels(path: Path) -> np.ndarray:
    """The pixels of an X window dump (ZPixmap, 32 bits per pixel) as a (H, W) uint32 array."""
    raw = path.read_bytes()
    header = np.frombuffer(raw[:100], dtype=">u4")
    size, width, height, bytes_per_line, ncolors = header[0], header[4], header[5], header[12], header[19]
    start = int(size) + int(ncolors) * 12
    rows = np.frombuffer(raw[start:start + int(bytes_per_line) * int(height)], dtype=np.uint8)
    return rows.reshape(int(height), int(bytes_per_line))[:, :int(width) * 4].view("<u4")


def grab(path: Path) -> bool:
    """Dump the root window to ``path`` (.xwd); True when the screen is not one uniform colour."""
    subprocess.run(["xwd", "-root", "-silent", "-out", str(path)], check=True)
    pixels = xwd_pixels(path)
    return bool(pixels.min() != pixels.max())


def screenshot(name: str) -> None:
    index = len(LOG["screenshots"]) + 1
    xwd = OUT / f"{index:02d}_{name}.xwd"
    png = xwd.with_suffix(".png")
    grab(xwd)
    subprocess.run(["convert", f"xwd:{xwd}", f"png:{png}"], check=True)
    xwd.unlink()
    LOG["screenshots"].append(png.name)
    say(f"screenshot {png.name}")


def areas(kind: str):
    return [a for w in bpy.context.window_manager.windows for a in w.screen.areas if a.type == kind]


def context_for(kind: str = "VIEW_3D") -> dict:
    """Window, area and main region of the first area of ``kind`` (for temp_override)."""
    window = bpy.context.window_manager.windows[0]
    area = next(a for a in window.screen.areas if a.type == kind)
    region = next(r for r in area.regions if r.type == "WINDOW")
    return {"window": window, "screen": window.screen, "area": area, "region": region}


def redraw() -> None:
    for window in bpy.context.window_manager.windows:
        for area in window.screen.areas:
            area.tag_redraw()


def has_op(name: str) -> bool:
    return hasattr(bpy.types, "URUSHI_OT_" + name)


def call(name: str, /, *args, expect: str = "FINISHED", **kwargs) -> set[str]:
    """Run ``bpy.ops.urushi.<name>(*args, **kwargs)`` in the 3D viewport's context; log and return
    its result (an error unless it is ``{expect}``)."""
    with bpy.context.temp_override(**context_for()):
        result = getattr(bpy.ops.urushi, name)(*args, **kwargs)
    say(f"bpy.ops.urushi.{name} -> {sorted(result)}")
    if result != {expect}:
        LOG["steps"].append({"op": name, "result": sorted(result)})
        LOG["errors"].append(f"bpy.ops.urushi.{name} returned {sorted(result)}")
    elif expect == "FINISHED":
        LOG["steps"].append({"op": name, "result": sorted(result)})
    return result


# ---------------------------------------------------------------------------------------------- steps
def setup() -> None:
    """Sidebar open; the Properties editor on the Material tab of the (selected, active) cube."""
    for area in areas("VIEW_3D"):
        area.spaces.active.show_region_ui = True
    # Cycles: the measured materials are Cycles materials, and its previews render in a job
    # instead of compiling EEVEE shaders on the main thread (minutes with llvmpipe).
    bpy.context.scene.render.engine = "CYCLES"
    cube = bpy.data.objects.get("Cube")
    if cube is not None:
        cube.select_set(True)
        bpy.context.view_layer.objects.active = cube
    for area in areas("PROPERTIES"):
        area.spaces.active.context = "MATERIAL"


def roughness() -> bool:
    if not has_op("measure_roughness"):
        return False
    props = bpy.context.scene.urushi.roughness
    props.height_unit, props.pitch_x_um, props.pitch_y_um = "um", 2.0, 2.0
    props.sample_name = "synthetic sinusoids"
    call("measure_roughness", filepath=SAMPLES["heightmap"])
    return True


def _add_files(role: str, paths: list[str]) -> None:
    folder = os.path.dirname(paths[0])
    call("hdr_add_files", role=role, directory=folder, files=[{"name": os.path.basename(p)} for p in paths])


def merge() -> bool:
    if not has_op("merge_hdr"):
        return False
    _add_files("BRACKET", SAMPLES["bracket"])
    _add_files("WHITE", SAMPLES["white"])
    bpy.context.scene.urushi.hdr.output_path = str(OUT / "merged.exr")
    call("merge_hdr")
    return True


def fit_flat() -> bool:
    if not has_op("fit_flat"):
        return False
    props = bpy.context.scene.urushi.fit_flat
    props.source, props.filepath, props.deg_per_px = "FILE", SAMPLES["flat_exr"], 0.1
    props.sample_name = "synthetic m 0.01"
    call("fit_flat")
    return True


def calibrate() -> bool:
    if not (has_op("library_load_presets") and has_op("calibrate")):
        return False
    call("library_load_presets")
    call("calibrate")
    return True


#: Mouse-wheel clicks that bring the sidebar's Measured Material section on screen (it lies
#: below the 2800 px screen after the plots); the next step scrolls back.
MATERIAL_SCROLL_CLICKS = 40


def scroll_sidebar(clicks: int):
    """Turn the mouse wheel over the sidebar: down for clicks > 0, up for clicks < 0."""
    window, region = bpy.context.window_manager.windows[0], sidebar()
    x, y = region.x + region.width // 2, window.height - (region.y + region.height // 2)
    subprocess.run(["xdotool", "mousemove", str(x), str(y), "click", "--repeat", str(abs(clicks)),
                    "--delay", "20", "5" if clicks > 0 else "4"], check=True)
    yield SETTLE_S


def material():
    """A material from m = 0.01; the sidebar is scrolled to its panel for the screenshot."""
    if not has_op("create_material"):
        return False
    props = bpy.context.scene.urushi.material
    props.source, props.m, props.builder = "M", 0.01, "cook-torrance"
    call("create_material")
    yield from scroll_sidebar(MATERIAL_SCROLL_CLICKS)
    return True


def material_warnings():
    """A material from R = 0.01: eq. 13 clamps m; the Material tab shows the warning it keeps."""
    if not has_op("create_material"):
        return False
    yield from scroll_sidebar(-MATERIAL_SCROLL_CLICKS)
    props = bpy.context.scene.urushi.material
    props.source, props.R, props.builder = "R", 0.01, "cook-torrance"
    call("create_material")
    redraw()   # the provenance panel grows by several lines: let the panel layout settle twice
    yield SETTLE_S
    redraw()
    return True


def open_plot():
    """The calibration plot at full size: no Image Editor is open, so a new window shows it."""
    if not has_op("open_image"):
        return False
    call("open_image", image_name=user_scene().urushi.calibration.plot.name)
    yield SETTLE_S
    return True


#: The preset the Asset Browser step drops onto the Cube (a red asset, unlike the Cube's grey).
DROP_ASSET = "Urushi sake cup"
#: Longest wait for the Asset Browser's parameters (they exist once the area has been drawn).
ASSET_BROWSER_TIMEOUT_S = 30.0


def _split_off_asset_browser(window: bpy.types.Window) -> bpy.types.Area:
    """Split the viewport; the new lower part becomes an Asset Browser."""
    view = context_for()["area"]
    before = {a.as_pointer() for a in window.screen.areas}
    with bpy.context.temp_override(**context_for()):
        bpy.ops.screen.area_split(direction='HORIZONTAL', factor=0.4)
    area = next(a for a in window.screen.areas if a.as_pointer() not in before)
    area.ui_type = "ASSETS"
    say(f"asset browser split off the viewport ({view.width} px wide)")
    return area


def _mouse_over(obj: bpy.types.Object) -> None:
    """Move the X pointer over ``obj``'s origin in the viewport (the drop reads the pointer)."""
    from bpy_extras import view3d_utils

    ctx = context_for()
    region = ctx["region"]
    x, y = view3d_utils.location_3d_to_region_2d(region, ctx["area"].spaces.active.region_3d,
                                                 obj.matrix_world.translation)
    screen_y = ctx["window"].height - (region.y + int(y))   # X11 counts rows from the top
    subprocess.run(["xdotool", "mousemove", str(region.x + int(x)), str(screen_y)], check=True)


def asset_browser():
    """Publish the library as assets (Publish as Assets registers the folder as "Urushi Measured"),
    show it in an Asset Browser with its previews, and drop the sake cup onto the Cube.

    The drop is the operator a drop from the Asset Browser runs (``object.drop_named_material``,
    invoked with the pointer over the Cube, after the asset is appended as the browser's "Append"
    does): an xdotool drag from a tile does not start Blender's drag under Xvfb (tried with slow,
    small and batched moves), so the drag gesture itself is not checked."""
    if not has_op("library_publish"):
        return False
    window = bpy.context.window_manager.windows[0]
    window.scene = user_scene()   # the capture steps left the window on their scene
    yield from no_preview_rendering()
    out = OUT / "assets" / "Urushi Measured.blend"
    out.parent.mkdir(exist_ok=True)
    call("library_publish", filepath=str(out))
    area = _split_off_asset_browser(window)
    t0 = time.monotonic()
    while area.spaces.active.params is None:
        if time.monotonic() - t0 > ASSET_BROWSER_TIMEOUT_S:
            raise RuntimeError(f"the Asset Browser did not initialise within {ASSET_BROWSER_TIMEOUT_S:.0f} s")
        redraw()
        yield 0.5
    area.spaces.active.params.asset_library_reference = "Urushi Measured"
    for _ in range(6):   # listed and indexed in a worker thread (Blender 5.2.2 crashed there on NaN metadata)
        redraw()
        yield 1.0
    cube = user_scene().objects["Cube"]
    _mouse_over(cube)
    yield 0.5
    with bpy.data.libraries.load(str(out), link=False, assets_only=True) as (src, dst):
        dst.materials = [DROP_ASSET]
    material = dst.materials[0]
    with bpy.context.temp_override(**context_for()):
        result = bpy.ops.object.drop_named_material("INVOKE_DEFAULT", session_uid=material.session_uid)
    say(f"bpy.ops.object.drop_named_material -> {sorted(result)}")
    LOG["assets"] = {"library": area.spaces.active.params.asset_library_reference, "drop": sorted(result),
                     "browser_s": round(time.monotonic() - t0, 1), "material": material.name,
                     "slots": [slot.material.name if slot.material else None for slot in cube.material_slots],
                     "m": material["urushi"]["m"], "R": material["urushi"]["R"],   # the provenance came along
                     "c0": user_scene().urushi.calibration.c0, "c1": user_scene().urushi.calibration.c1}
    say(f"asset browser: {LOG['assets']}")
    return True


def library_material() -> bool:
    if not has_op("library_apply"):
        return False
    bpy.context.scene.urushi.library_index = 0
    call("library_apply", builder="principled")
    return True


def no_preview_rendering():
    """Wait while a material preview renders: Build Capture Scene is greyed meanwhile
    (addon/scenes.preview_rendering), as a user would wait for the button."""
    t0 = time.monotonic()
    while bpy.app.is_job_running('RENDER_PREVIEW'):
        if time.monotonic() - t0 > PREVIEW_TIMEOUT_S:
            raise RuntimeError(f"a material preview still renders after {PREVIEW_TIMEOUT_S:.0f} s")
        yield 0.5


def capture_scene():
    if not has_op("build_capture_scene"):
        return False
    yield from no_preview_rendering()
    props = bpy.context.scene.urushi.capture
    props.preset, props.deg_per_px, props.width, props.height = "flat", 0.1, 64, 64
    call("build_capture_scene")
    return True


def fit_curved():
    """Capture scene of the sphere, then the curved fit as a user starts it (INVOKE_DEFAULT: modal,
    worker thread, timer); wait until it has stored its result."""
    if not (has_op("build_capture_scene") and has_op("fit_curved")):
        return False
    props = bpy.context.scene.urushi.capture
    props.preset, props.width, props.height = "sake-cup", 64, 64
    props.property_unset("deg_per_px")  # the photo's: the presets' 0.0246 °/px, not the flat step's 0.1
    props.mesh_path = SAMPLES["mesh"]
    # The capture lives in its own scene: the factory Cube stays out of the fit's renders and
    # the flat step's sample is replaced by the sphere (nothing to hide or pick by hand).
    yield from no_preview_rendering()
    call("build_capture_scene")
    props.hdr_path = SAMPLES["curved_hdr"]
    if call("fit_curved", "INVOKE_DEFAULT", expect="RUNNING_MODAL") != {"RUNNING_MODAL"}:
        return True
    t0 = time.monotonic()
    while props.running:
        if time.monotonic() - t0 > FIT_CURVED_TIMEOUT_S:
            raise RuntimeError(f"the curved fit still runs after {FIT_CURVED_TIMEOUT_S:.0f} s ({props.status})")
        yield 0.5
    # A modal operator's last return value is not handed to the caller: the stored result is.
    finished = props.has_result and props.status.startswith("m = ")
    say(f"fit_curved finished after {time.monotonic() - t0:.1f} s: {props.status}")
    LOG["steps"].append({"op": "fit_curved", "result": ["FINISHED"] if finished else [props.status],
                         "m": props.m})
    if not finished:
        LOG["errors"].append(f"bpy.ops.urushi.fit_curved ended with status {props.status!r}")
    return True


#: (screenshot name, step), in the order of the workflow. The screen is tall enough to show
#: every panel of the sidebar at once (scrolling it from a script moves it a few pixels only).
WORKFLOW = (
    ("roughness", roughness),
    ("hdr_merge", merge),
    ("flat_fit", fit_flat),
    ("calibration", calibrate),
    ("material", material),
    ("material_warnings", material_warnings),
    ("library_material", library_material),
    ("capture_scene", capture_scene),
    ("fit_curved", fit_curved),
    ("asset_browser", asset_browser),
    ("open_plot", open_plot),
)


# ------------------------------------------------------------------------------------------ undo checks
#: Prefix of the session log's undo lines: ``urushi-undo: {"op": …, "ok": …, …}`` (one JSON object).
UNDO_TAG = "urushi-undo:"


def user_scene() -> bpy.types.Scene:
    """The scene the workflow started in (looked up afresh: an undo reloads every datablock)."""
    return bpy.data.scenes[LOG["user_scene"]]


def library_state() -> list:
    return [item.name for item in user_scene().urushi.library]


def _material_state() -> dict:
    cube = bpy.data.objects["Cube"]
    return {"materials": len(bpy.data.materials),
            "slots": [slot.material.name if slot.material else None for slot in cube.material_slots]}


def _select_cube() -> None:
    for obj in user_scene().objects:
        obj.select_set(obj.name == "Cube")


def _prepare_material() -> None:
    _select_cube()
    props = user_scene().urushi.material
    props.source, props.m, props.builder = "M", 0.02, "principled"


def _prepare_capture() -> None:
    """Remove the workflow's capture scene (it carries Urushi's mark, addon/scenes.MARK), so that
    the operator makes a new one."""
    for scene in [s for s in bpy.data.scenes if s.get("urushi_capture")]:
        bpy.data.scenes.remove(scene)


def _prepare_presets() -> None:
    user_scene().urushi.library.clear()


def _prepare_roughness() -> None:
    props = user_scene().urushi.roughness
    props.pitch_x_um = props.pitch_y_um = 4.0  # half the slopes: an R unlike the workflow's


def _roughness_state() -> dict:
    props = user_scene().urushi.roughness
    item = next((i for i in user_scene().urushi.library if i.name == props.sample_name), None)
    return {"R": props.R, "library_R": item.R if item is not None else None}


def _library_m(name: str) -> float | None:
    item = next((i for i in user_scene().urushi.library if i.name == name), None)
    return item.m if item is not None and item.has_m else None


def _prepare_fit_flat() -> None:
    # Twice the workflow's angular step: the same pixels read as a lobe twice as wide (another m).
    user_scene().urushi.fit_flat.deg_per_px = 0.2


def _fit_flat_state() -> dict:
    props = user_scene().urushi.fit_flat
    return {"m": props.m, "library_m": _library_m(props.sample_name)}


def _prepare_calibrate() -> None:
    props = user_scene().urushi.calibration
    for key in ("valid", "c0", "c1", "n"):
        props.property_unset(key)


def _calibration_state() -> dict:
    props = user_scene().urushi.calibration
    return {"valid": props.valid, "c0": props.c0, "c1": props.c1, "n": props.n}


def _prepare_merge() -> None:
    """A new output file: the operator then loads a new image datablock (the workflow's stays)."""
    props = user_scene().urushi.hdr
    props.output_path = str(OUT / "merged_undo.exr")
    props.image, props.result_path = None, ""


def _merge_state() -> dict:
    props = user_scene().urushi.hdr
    return {"images": sorted(i.name for i in bpy.data.images), "result_path": props.result_path,
            "image": props.image.name if props.image else None}


def _activate_sample(index: int):
    """Prepare function: make library entry ``index`` (negative: from the end) the active one."""
    def prepare() -> None:
        props = user_scene().urushi
        props.library_index = index % len(props.library)
    return prepare


def _prepare_library_apply() -> None:
    _select_cube()
    _activate_sample(0)()  # a preset: it has m or R (the last entries, library_add's, have neither)


#: (operator, keyword arguments, prepare the state before it, the state it changes), in this order.
UNDO_CHECKS = (
    ("measure_roughness", {"filepath": SAMPLES["heightmap"]}, _prepare_roughness, _roughness_state),
    ("create_material", {}, _prepare_material, _material_state),
    ("build_capture_scene", {}, _prepare_capture, lambda: sorted(s.name for s in bpy.data.scenes)),
    ("library_load_presets", {}, _prepare_presets, library_state),
    ("library_add", {"name": "Undo check"}, lambda: None, library_state),
    ("fit_flat", {}, _prepare_fit_flat, _fit_flat_state),
    ("calibrate", {}, _prepare_calibrate, _calibration_state),
    ("merge_hdr", {}, _prepare_merge, _merge_state),
    ("library_apply", {"builder": "cook-torrance"}, _prepare_library_apply, _material_state),
    ("library_duplicate", {}, _activate_sample(0), library_state),
    ("library_remove", {}, _activate_sample(-1), library_state),
)


def _ed(name: str) -> set[str]:
    """``bpy.ops.ed.<name>()`` in the window's context (undo needs a window)."""
    with bpy.context.temp_override(**context_for()):
        return getattr(bpy.ops.ed, name)()


def undo_checks():
    """Each data-changing operator once more, then Edit > Undo and Redo: undo must give back the
    state before the operator, redo the state after it. One UNDO_TAG line per operator."""
    window = bpy.context.window_manager.windows[0]
    window.scene = user_scene()  # the capture steps may have left the window elsewhere
    for name, kwargs, prepare, state in UNDO_CHECKS:
        if not has_op(name):
            continue
        check = {"op": name}
        yield from no_preview_rendering()
        try:
            prepare()
            # The step "before": direct edits (prepare, the workflow's settings) are in no step.
            with bpy.context.temp_override(**context_for()):
                bpy.ops.ed.undo_push(message=f"before urushi.{name}")
            check["before"] = state()
            # undo=True: pushed like a click in the UI (bpy.ops from a script pushes no undo step).
            check["result"] = sorted(call(name, "EXEC_DEFAULT", True, **kwargs))
            check["after"] = state()
            yield 0.2
            check["undo"] = sorted(_ed("undo"))
            yield 0.2
            check["undone"] = state()
            check["redo"] = sorted(_ed("redo"))
            yield 0.2
            check["redone"] = state()
            check["ok"] = (check["result"] == ["FINISHED"] and check["after"] != check["before"]
                           and check["undone"] == check["before"] and check["redone"] == check["after"])
        except Exception:
            traceback.print_exc()
            check["ok"], check["exception"] = False, traceback.format_exc().strip().splitlines()[-1]
        LOG.setdefault("undo", []).append(check)
        print(UNDO_TAG, json.dumps(check), flush=True)


def sidebar() -> bpy.types.Region:
    return next(r for r in context_for()["area"].regions if r.type == "UI")


def drag(x0: int, y: int, x1: int):
    """Drag with the left button from (x0, y) to (x1, y), in screen pixels from the top left."""
    subprocess.run(["xdotool", "mousemove", str(x0), str(y), "mousedown", "1"], check=True)
    yield 0.3
    subprocess.run(["xdotool", "mousemove", str((x0 + x1) // 2), str(y)], check=True)
    yield 0.3
    subprocess.run(["xdotool", "mousemove", str(x1), str(y), "mouseup", "1"], check=True)
    yield 0.5


def widen_sidebars():
    """Widen the viewport sidebar and the Properties editor (their default widths cut the labels)."""
    window = bpy.context.window_manager.windows[0]
    region = sidebar()
    # The sidebar overlaps the viewport: its edge can be grabbed only beside a panel, near the top.
    y = window.height - (region.y + region.height) + 60
    yield from drag(region.x + 2, y, region.x + 2 - SIDEBAR_EXTRA_PX)
    props = areas("PROPERTIES")[0]
    y = window.height - (props.y + props.height // 2)
    yield from drag(props.x - 1, y, props.x - 1 - PROPERTIES_EXTRA_PX)


def open_urushi_tab():
    """Click down the sidebar's tab strip until its tab is Urushi's.

    ``Region.active_panel_category`` is read-only in a window, and switching tabs is not an
    operator, so the session does what a user does, through the X server (xdotool).
    """
    window = bpy.context.window_manager.windows[0]
    region = sidebar()
    x = region.x + region.width - 10  # the tab strip runs along the region's right edge
    top = window.height - (region.y + region.height)  # X11 counts rows from the top
    for y in range(top + 10, top + region.height, 12):
        if sidebar().active_panel_category == "Urushi":
            return
        subprocess.run(["xdotool", "mousemove", str(x), str(y), "click", "1"], check=True)
        yield 0.3
    raise RuntimeError(f"no Urushi tab in the sidebar (it shows {sidebar().active_panel_category!r})")


# ----------------------------------------------------------------------------------------- Esc check
#: Height map big enough that Measure Roughness runs for seconds, so that Esc comes while it runs.
ESC_SHAPE = (2801, 2801)  # long enough on an idle machine (1601² ended before the Esc arrived)
ESC_TIMEOUT_S = 120.0


def esc_cancels():
    """Measure Roughness as a drop on the viewport starts it (INVOKE_DEFAULT with the file: modal, the
    work in a worker thread); Esc through the X server, as a user presses it. The job must end
    (the operator's poll is true again), with the stored R and the library unchanged."""
    if not has_op("measure_roughness"):
        return
    window = bpy.context.window_manager.windows[0]
    window.scene = user_scene()
    path = OUT / "esc_scan.npy"
    np.save(path, np.random.default_rng(0).normal(0.0, 0.05, ESC_SHAPE))  # µm, 2 µm pitch (the workflow's)
    props = user_scene().urushi.roughness
    esc = {"R_before": props.R, "library_before": library_state()}
    esc["started"] = sorted(call("measure_roughness", "INVOKE_DEFAULT", expect="RUNNING_MODAL", filepath=str(path)))
    yield 0.2
    with bpy.context.temp_override(**context_for()):
        esc["running"] = not bpy.ops.urushi.measure_roughness.poll()  # greyed while its job runs
    area = context_for()["area"]
    x, y = area.x + area.width // 2, window.height - (area.y + area.height // 2)
    subprocess.run(["xdotool", "mousemove", str(x), str(y), "key", "Escape"], check=True)
    t0 = time.monotonic()
    while True:
        with bpy.context.temp_override(**context_for()):
            if bpy.ops.urushi.measure_roughness.poll():
                break
        if time.monotonic() - t0 > ESC_TIMEOUT_S:
            raise RuntimeError(f"Measure Roughness still runs {ESC_TIMEOUT_S:.0f} s after Esc")
        yield 0.2
    esc["ended_after_s"] = round(time.monotonic() - t0, 1)
    esc["R_after"], esc["library_after"] = user_scene().urushi.roughness.R, library_state()
    esc["end"] = bpy.types.URUSHI_OT_measure_roughness.last_end  # operators/_job.JobOperator.last_end
    LOG["esc"] = esc
    say(f"Esc check: {esc}")


# ------------------------------------------------------------------------ drop and menu-search checks
#: Longest wait for the dropped height map's Measure Roughness and for the menu search's operator.
DROP_TIMEOUT_S = SEARCH_TIMEOUT_S = 60.0


def _pointer_to_viewport() -> None:
    window, area = bpy.context.window_manager.windows[0], context_for()["area"]
    x, y = area.x + area.width // 2, window.height - (area.y + area.height // 2)
    subprocess.run(["xdotool", "mousemove", str(x), str(y)], check=True)


def drop_height_map():
    """A .x3p dropped onto the viewport, as Blender handles a file dropped from the desktop:
    ``wm.drop_import_file`` (the operator Blender runs for an OS drop) picks the FileHandler whose
    extensions and ``poll_drop`` match (panels/menus.URUSHI_FH_height_map) and invokes Measure
    Roughness with the file filled in; it runs as a modal job. The X drag itself (XDND) is not
    simulated: xdotool has no XDND drag source."""
    if not has_op("measure_roughness"):
        return
    path = Path(SAMPLES["x3p"])
    props = user_scene().urushi.roughness
    props.sample_name = "dropped scan"
    with bpy.context.temp_override(**context_for()):
        result = bpy.ops.wm.drop_import_file("INVOKE_DEFAULT", directory=str(path.parent),
                                             files=[{"name": path.name}])
    t0 = time.monotonic()
    while True:
        with bpy.context.temp_override(**context_for()):
            if bpy.ops.urushi.measure_roughness.poll():   # greyed while its job runs
                break
        if time.monotonic() - t0 > DROP_TIMEOUT_S:
            raise RuntimeError(f"Measure Roughness of the dropped file still runs after {DROP_TIMEOUT_S:.0f} s")
        yield 0.2
    item = next((i for i in user_scene().urushi.library if i.name == props.sample_name), None)
    LOG["drop"] = {"result": sorted(result), "filepath": props.filepath, "R": props.R,
                   "library_R": item.R if item is not None else None,
                   "end": bpy.types.URUSHI_OT_measure_roughness.last_end}
    say(f"drop check: {LOG['drop']}")


def menu_search():
    """Menu search (what F3 runs: ``wm.search_menu``) over the viewport, the operator's label typed and
    Enter through the X server, as a user finds an operator. Load Paper Presets (Object ▸ Urushi)
    must run: the emptied library is refilled. The F3 key itself is not sent: xdotool's F3 does not
    reach Blender under Xvfb (Esc and typed letters do)."""
    if not has_op("library_load_presets"):
        return
    user_scene().urushi.library.clear()
    _pointer_to_viewport()
    yield 0.3
    with bpy.context.temp_override(**context_for()):
        opened = bpy.ops.wm.search_menu("INVOKE_DEFAULT")
    yield 1.0
    subprocess.run(["xdotool", "type", "--delay", "50", "Load Paper Presets"], check=True)
    yield 3.0   # under load the popup takes the typed letters a second or two later
    screenshot("menu_search")
    subprocess.run(["xdotool", "key", "Return"], check=True)
    t0 = time.monotonic()
    while not library_state() and time.monotonic() - t0 < SEARCH_TIMEOUT_S:
        yield 0.5
    LOG["search"] = {"opened": sorted(opened), "typed": "Load Paper Presets", "library": library_state()}
    say(f"menu search check: {LOG['search']}")


def session():
    """Generator of the session: yields seconds to wait before it is resumed."""
    t0 = time.monotonic()
    probe = OUT / "probe.xwd"
    while not grab(probe):
        if time.monotonic() - t0 > FIRST_DRAW_TIMEOUT_S:
            raise RuntimeError(f"the window was not drawn within {FIRST_DRAW_TIMEOUT_S:.0f} s")
        yield 1.0
    probe.unlink()
    LOG["first_draw_s"] = round(time.monotonic() - t0, 1)
    say(f"window drawn after {LOG['first_draw_s']} s")
    LOG["user_scene"] = bpy.context.window_manager.windows[0].scene.name
    setup()
    redraw()
    yield SETTLE_S
    yield from open_urushi_tab()
    yield from widen_sidebars()
    say(f"sidebar tab: {sidebar().active_panel_category} ({sidebar().width} x {sidebar().height} px)")
    redraw()
    yield SETTLE_S
    screenshot("urushi_tab")
    # Esc first, while the main window is the only one: a later step opens an Image Editor window,
    # which can lie over the viewport and take the key press.
    yield from esc_cancels()
    yield from drop_height_map()
    yield from menu_search()
    for name, step in WORKFLOW:
        try:
            ran = step()
            if inspect.isgenerator(ran):
                ran = yield from ran
            if not ran:
                LOG["skipped"].append(name)
                say(f"skipped {name}: its operators are not registered")
                continue
        except Exception:  # the step failed: log it, show the panel anyway, go on with the next
            traceback.print_exc()
            LOG["errors"].append(f"{name}: " + traceback.format_exc().strip().splitlines()[-1])
        redraw()
        yield SETTLE_S
        screenshot(name)
    t0 = time.monotonic()
    yield from undo_checks()
    say(f"undo checks done in {time.monotonic() - t0:.1f} s")


def finish(ok: bool) -> None:
    LOG["ok"] = ok and not LOG["errors"]
    (OUT / "session.json").write_text(json.dumps(LOG, indent=1), encoding="utf-8")
    say("done" if LOG["ok"] else f"failed: {LOG['errors']}")
    bpy.ops.wm.quit_blender()


_RUN = session()


def tick():
    try:
        return next(_RUN)
    except StopIteration:
        finish(True)
    except Exception:
        traceback.print_exc()
        screenshot("failure")
        LOG["errors"].append(traceback.format_exc(limit=1).strip().splitlines()[-1])
        finish(False)
    return None


OUT.mkdir(parents=True, exist_ok=True)
bpy.app.timers.register(tick, first_interval=1.0, persistent=True)
