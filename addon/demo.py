"""Step 4 of ``urushi demo``, the Blender side: materials, the sake cup fit, renders, demo.blend.

:func:`blender_step` is passed to :func:`urushi.core.demo.run`. On the run's recovered
samples it

1. builds one measured Cook–Torrance material per sample (m from the HDR fit, the
   sample's diffuse colour, provenance: R, files);
2. builds the flat capture scene of step 2 with lacquer C's material;
3. makes the sake cup (a body of revolution, written as OBJ in mm and read back as a
   scanner's mesh would be), gives it the synthetic red lacquer spectrum (CSV, D65 →
   base colour) and the true m of the paper's sake cup (eq. 13 at R = 0.256), renders its
   "photo" in the paper's sake-cup capture with every light path (12 bounces), and fits m
   to it with fit-curved's analytic method (:func:`urushi.addon.curved.fit_curved`);
4. renders the cup on a tray of the same material (a presentation scene: softbox, strip
   lights, AgX, one exposure) with each sample's material and with its own fitted red one;
5. saves ``demo.blend`` with the materials and the three scenes.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
import bpy
import numpy as np

from ..core.capture import description as capture_mod
from ..core.fit import curved as core_curved
from ..core import hdr
from ..core.capture import mesh_io
from ..core.calibration import regression
from ..core.optics import spectra
from ..core.capture import simulation_plan as sp
from ..core.util.atomic import atomic_path, write_text_atomic
from ..core.demo import plots
from ..core.demo.pipeline import DemoRun
from ..core.demo.samples import SAKE_CUP_R_TRUE
from ..core.synthetic import shapes
from ..core.synthetic import spectra as synthetic_spectra
from . import curved, demo_anisotropic, materials, node_compat, render, scenes

#: The towel holder's true m: the paper's fit to its front (Fig. 19a, §6.2).
TOWEL_HOLDER_M_TRUE = 0.030


def _material_for(s) -> bpy.types.Material:
    mat = materials.build_material(f"Urushi {s.sample.name}", s.fit.m, base_color=s.sample.base_color,
                                   provenance={"R": s.roughness.R, "calibration": "urushi demo (synthetic)",
                                               "sample": s.sample.name,
                                               "source_files": [str(s.scan_file), str(s.hdr_file)]})
    mat.use_fake_user = True
    return mat


def _new_scene(name: str) -> bpy.types.Scene:
    return bpy.data.scenes.new(name)


def _cup_capture(run: DemoRun, preset: str = "sake-cup") -> capture_mod.Capture:
    """The paper's ``preset`` capture (§6) with the paper's camera (0.0246°/px), ``cup_px``² px about the
    object's centre: the highlight spans the pixels it spans in the paper (at the paper's field of
    view on 128² px it is one pixel wide, and m is ±5 %; tests/bpy/test_demo.py)."""
    return capture_mod.preset(preset, width=run.cfg.cup_px, height=run.cfg.cup_px)


def _direct_vs_interreflection(name: str, scene: bpy.types.Scene, cap: capture_mod.Capture, obj: bpy.types.Object,
                               shot: hdr.HDRImage, mesh: "mesh_io.Mesh", m_true: float) -> list[dict]:
    """fit-curved with direct light only (analytic) and interreflection-aware on one photo: the demo's rows."""
    rows = []
    for method, label in (("analytic", "direct light only (analytic)"), ("interreflection", "interreflection-aware")):
        f = curved.fit_curved(scene, cap, obj, shot.rgb, shot.valid, method=method, mesh=mesh, verify=False)
        rows.append({"object": name, "method": label, "m true": m_true, "m": f.m, "±": f.m_stderr,
                     "error": f.m / m_true - 1, "interreflection share": f.indirect_share,
                     "renders": " + ".join(f"{e.kind} {e.samples} spp {e.seconds:.2f} s" for e in f.render_log),
                     "seconds": f.seconds})
    return rows


def _towel_holder_rows(run: DemoRun) -> tuple[list[dict], bpy.types.Scene]:
    """The towel holder (concave grooved front) in the paper's towel-holder capture: photo with every
    light path at the paper's m, then both fits. Returns (rows, its capture scene)."""
    mesh = shapes.towel_holder()
    cap = _cup_capture(run, "towel-holder")
    scene = _new_scene("Urushi Demo Towel Holder Capture")
    true_mat = curved.specular_material(TOWEL_HOLDER_M_TRUE, spectra.URUSHI_IOR)
    built = scenes.build_capture_scene(scene, cap, mesh=mesh, material=true_mat, samples=run.cfg.cup_samples)
    render.apply_plan(scene, sp.all_effects_plan(cap, run.cfg.cup_samples))
    photo = render.render_passes(scene, ("combined",))["combined"][..., :3].astype(np.float32)
    shot = hdr.HDRImage(rgb=photo, valid=np.ones(photo.shape[:2], bool), variance=np.full_like(photo, np.nan),
                        meta={"synthetic": True})
    return _direct_vs_interreflection("towel holder (front)", scene, cap, built.object, shot, mesh,
                                      TOWEL_HOLDER_M_TRUE), scene


# The presentation render (not a measurement): a tray and strip softboxes whose reflections
# the eye can judge, AgX so that highlights roll off instead of clipping, one exposure for all.
LOOK_VIEW_TRANSFORM = "AgX"
LOOK_EXPOSURE_EV = 0.0
TRAY_RADIUS_M = 0.085


def _tray_mesh() -> "mesh_io.Mesh":
    """A flat round tray (bon) under the cup, top at the cup's foot (z = −2 mm), half-round edge [m].

    Walked from the top's centre outward, round the edge, back under: the outside on the left.
    """
    top, thick = -0.002, 0.008
    edge_r = TRAY_RADIUS_M - thick / 2
    theta = np.linspace(np.pi / 2, -np.pi / 2, 9)[1:]
    r = np.concatenate([np.linspace(0.0, edge_r, 24), edge_r + thick / 2 * np.cos(theta),
                        np.linspace(edge_r, 0.0, 6)[1:]])
    z = np.concatenate([np.full(24, top), top - thick / 2 + thick / 2 * np.sin(theta), np.full(5, top - thick)])
    return shapes.revolve(r, z, n_around=160, name="tray")


def _world_gradient(name: str) -> bpy.types.World:
    """A dim studio: dark below the horizon, a grey sky brightening upward (view direction z)."""
    world = bpy.data.worlds.new(name)
    tree = node_compat.ensure_node_tree(world)
    background = next(n for n in tree.nodes if n.type == 'BACKGROUND')
    coords = tree.nodes.new("ShaderNodeTexCoord")
    split = tree.nodes.new("ShaderNodeSeparateXYZ")
    ramp = tree.nodes.new("ShaderNodeMapRange")
    ramp.inputs["From Min"].default_value = -0.05
    ramp.inputs["From Max"].default_value = 0.8
    ramp.inputs["To Min"].default_value = 0.1
    ramp.inputs["To Max"].default_value = 1.0
    ramp.clamp = True
    tree.links.new(coords.outputs["Generated"], split.inputs[0])
    tree.links.new(split.outputs["Z"], ramp.inputs["Value"])
    tree.links.new(ramp.outputs["Result"], background.inputs["Color"])
    background.inputs["Strength"].default_value = 0.25
    return world


def _softbox(scene: bpy.types.Scene, name: str, position, size: tuple[float, float], energy_w: float) -> None:
    light = bpy.data.objects.new(name, bpy.data.lights.new(name, 'AREA'))
    light.data.shape = 'RECTANGLE'
    light.data.size, light.data.size_y = size
    light.data.energy = energy_w
    light.matrix_world = scenes.look_at_matrix(position, (0.0, 0.0, 0.0))
    scene.collection.objects.link(light)


def _look_scene(obj_data: bpy.types.Mesh, run: DemoRun) -> tuple[bpy.types.Scene, list[bpy.types.Object]]:
    """The cup on a tray of the same material, two strip softboxes and a key, a gradient world."""
    scene = _new_scene("Urushi Demo Renders")
    scene.render.engine = 'CYCLES'
    scene.cycles.device = render.current_device()
    scene.cycles.samples = run.cfg.render_samples
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = True
    scene.cycles.denoiser = 'OPENIMAGEDENOISE'
    scene.cycles.max_bounces = 4
    scene.cycles.caustics_reflective = scene.cycles.caustics_refractive = False
    scene.cycles.seed = 0
    scene.render.resolution_x = scene.render.resolution_y = run.cfg.render_px
    scene.render.resolution_percentage = 100
    scene.view_settings.view_transform = LOOK_VIEW_TRANSFORM
    scene.view_settings.look = 'None'
    scene.view_settings.exposure = LOOK_EXPOSURE_EV
    scene.world = _world_gradient("Urushi Demo World")
    cup = bpy.data.objects.new("Urushi Demo Cup", obj_data.copy())
    tray = scenes.mesh_object("Urushi Demo Tray", _tray_mesh())
    for obj in (cup, tray):
        scene.collection.objects.link(obj)
    cam = bpy.data.objects.new("Urushi Demo Camera", bpy.data.cameras.new("Urushi Demo Camera"))
    cam.data.lens = 70.0
    elevation = math.radians(32.0)
    distance = 0.36
    cam.matrix_world = scenes.look_at_matrix((0.0, -distance * math.cos(elevation), distance * math.sin(elevation)),
                                             (0.0, 0.012, 0.0))
    scene.collection.objects.link(cam)
    scene.camera = cam
    # A wide softbox behind the cup, mirrored in the tray's front and inside the cup, and two
    # strips at the sides mirrored beside the cup: their edges are as sharp as the lobe allows.
    _softbox(scene, "Urushi Demo Softbox", (0.0, 0.27, 0.22), (0.16, 0.05), 3.0)
    for side in (-1.0, 1.0):
        _softbox(scene, f"Urushi Demo Strip {'LR'[side > 0]}", (0.11 * side, 0.25, 0.16), (0.015, 0.12), 1.0)
    return scene, [cup, tray]


def _render_display(scene: bpy.types.Scene) -> np.ndarray:
    """Render ``scene`` through its view transform (AgX): display-referred sRGB in [0, 1].

    Written by Blender as a 16-bit PNG (which applies the scene's view transform, unlike
    the linear EXR of :func:`urushi.addon.render.render_to_array`) and read back.
    """
    import tempfile

    import OpenImageIO as oiio

    settings = scene.render.image_settings
    settings.file_format = 'PNG'
    settings.color_mode = 'RGB'
    settings.color_depth = '16'
    with tempfile.TemporaryDirectory(prefix="urushi-look-") as tmp:
        path = Path(tmp) / "look.png"
        scene.render.filepath = str(path)
        bpy.ops.render.render(write_still=True, scene=scene.name)
        pixels = oiio.ImageBuf(str(path)).get_pixels(oiio.FLOAT)
    return np.asarray(pixels, dtype=np.float64)[..., :3]


def _display_to_linear(srgb: np.ndarray) -> np.ndarray:
    """Inverse sRGB curve, so that :func:`urushi.core.demo.plots.montage` (white = 1) shows
    the display-referred pixels as Blender wrote them."""
    return np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)


def _measured_materials(run: DemoRun) -> tuple[dict[str, bpy.types.Material], list[dict]]:
    """Sub-step 1: one material per sample, and the report's table of them."""
    mats = {s.sample.name: _material_for(s) for s in run.samples}
    rows = []
    for s in run.samples:
        prov = materials.material_provenance(mats[s.sample.name])
        rows.append({"material": mats[s.sample.name].name, "m": prov["m"], "R": prov["R"],
                     "Cycles roughness = √m": prov["roughness_input"], "IOR": prov["ior"]})
    return mats, rows


@dataclass
class _Cup:
    """Sub-step 3's sake cup: its capture, photo, fit and the two materials (true m, fitted m)."""

    cap: capture_mod.Capture
    scene: bpy.types.Scene
    built: scenes.CaptureScene
    mesh: "mesh_io.Mesh"
    red: tuple[float, ...]           #: linear RGB of the red lacquer spectrum under D65
    m_true: float
    true_mat: bpy.types.Material
    photo: np.ndarray
    photo_seconds: float
    files: dict[str, Path]           #: mesh, spectrum, photo


def _cup_photo(run: DemoRun, data_dir: Path) -> _Cup:
    """The sake cup at the paper's true m, rendered with every light path: the demo's "photo".

    Mesh and spectrum go through files, as a user's scan and spectrometer data would.
    """
    clock = run.clock
    clock.tick(0.1, "sake cup: mesh (OBJ), red lacquer spectrum (CSV)")
    mesh_file = shapes.write(shapes.sake_cup(), data_dir / "sake_cup.obj")
    mesh = mesh_io.read_mesh(mesh_file, units="mm")
    spectrum_file = write_text_atomic(data_dir / "red_urushi.csv",
                                      synthetic_spectra.to_csv_text(synthetic_spectra.red_urushi()))
    colour = spectra.reflectance_to_rgb(spectra.read_spectrum_csv(spectrum_file), "D65")
    red = tuple(max(0.0, c) for c in colour.rgb)
    m_true = float(regression.PAPER.c0 + regression.PAPER.c1 * SAKE_CUP_R_TRUE)
    true_mat = materials.build_material("Urushi sake cup (true m, photo only)", m_true, base_color=red,
                                        provenance={"R": SAKE_CUP_R_TRUE, "sample": "sake cup (synthetic truth)",
                                                    "source_files": [str(spectrum_file)]})
    cup_scene = _new_scene("Urushi Demo Sake Cup Capture")
    cap = _cup_capture(run)
    built = scenes.build_capture_scene(cup_scene, cap, mesh=mesh, material=true_mat, samples=run.cfg.cup_samples)
    clock.tick(0.15, f"sake cup: photo render {cap.width}² px, {run.cfg.cup_samples} spp, all light paths")
    render.apply_plan(cup_scene, sp.all_effects_plan(cap, run.cfg.cup_samples, diffuse=True))
    t_photo = time.perf_counter()
    photo = render.render_passes(cup_scene, ("combined",))["combined"][..., :3].astype(np.float32)
    t_photo = time.perf_counter() - t_photo
    photo_file = hdr.HDRImage(rgb=photo, valid=np.ones(photo.shape[:2], bool),
                              variance=np.full_like(photo, np.nan),
                              meta={"synthetic": True, "software": "urushi demo (Cycles)",
                                    "truth": {"m": m_true, "R": SAKE_CUP_R_TRUE}}).write(
        data_dir / "sake_cup_photo.exr", variance=False)
    return _Cup(cap, cup_scene, built, mesh, red, m_true, true_mat, photo, t_photo,
                {"mesh": mesh_file, "spectrum": spectrum_file, "photo": photo_file})


def _cup_fit(run: DemoRun, cup: _Cup, plots_dir: Path):
    """Fit m to the cup's photo (fit-curved, default method) and give the cup its fitted material."""
    run.clock.tick(0.35, "sake cup: fit-curved (default method: the plan picks analytic or interreflection-aware)")
    shot = hdr.read(cup.files["photo"])
    fit = curved.fit_curved(cup.scene, cup.cap, cup.built.object, shot.rgb, shot.valid,
                            mesh=cup.mesh, calibration=run.calibration,
                            progress=run.clock.scaled(0.35, 0.5, "fit-curved"))
    cup_mat = materials.build_material("Urushi sake cup (fit-curved)", fit.m, base_color=cup.red,
                                       provenance={"R": fit.R, "calibration": "urushi demo (synthetic)",
                                                   "sample": "sake cup", "source_files": [str(cup.files["photo"]),
                                                                                          str(cup.files["mesh"])]})
    cup_mat.use_fake_user = True
    cup.true_mat.use_fake_user = True
    cup.built.object.data.materials.clear()
    cup.built.object.data.materials.append(cup_mat)
    core_curved.plot_profiles(fit, plots_dir / "sake_cup_profile.png",
                              title=f"Sake cup: fit-curved ({fit.method}), m = {fit.m:.4g} (true {cup.m_true:.4g})")
    plots.save_rgb(cup.photo, plots_dir / "sake_cup_photo.png")
    return fit, cup_mat


def _assign(objs: list[bpy.types.Object], mat: bpy.types.Material) -> None:
    for obj in objs:
        obj.data.materials.clear()
        obj.data.materials.append(mat)


def _render_montage(run: DemoRun, cup: _Cup, mats: dict, fit, cup_mat, plots_dir: Path):
    """Sub-step 4: the cup on its tray in every measured material and its own fitted one."""
    look, objs = _look_scene(cup.built.object.data, run)
    images, labels = [], []
    # Glossiest first, so that the blur of the reflections grows along the rows.
    todo = ([(s.sample.name, mats[s.sample.name], s.fit.m, s.roughness.R)
             for s in sorted(run.samples, key=lambda s: s.fit.m)] + [("sake cup", cup_mat, fit.m, fit.R)])
    for k, (name, mat, m, R) in enumerate(todo):
        run.clock.tick(0.6 + 0.35 * k / len(todo), f"render {k + 1}/{len(todo)}: cup in {mat.name} "
                       f"({run.cfg.render_px}² px, {run.cfg.render_samples} spp)")
        _assign(objs, mat)
        images.append(_display_to_linear(_render_display(look)))
        labels.append(f"{name}: m = {m:.2g}, R = {R:.3f}")
    # One exposure for all panels (the scene's); the pixels are already display-referred (AgX).
    montage = plots.montage(images, labels, plots_dir / "renders.png", white=1.0)
    _assign(objs, cup_mat)
    return look, montage, len(images)


def _save_blend(blend: Path, keep: tuple[bpy.types.Scene, ...]) -> None:
    """Sub-step 5: demo.blend, without the empty scenes Blender started with."""
    for scene in list(bpy.data.scenes):
        if scene not in keep and not scene.objects:
            bpy.data.scenes.remove(scene)
    with atomic_path(blend) as tmp:
        # Blender keeps a ".blend1" backup of a file it overwrites: let it write a new one.
        Path(tmp).unlink(missing_ok=True)
        bpy.ops.wm.save_as_mainfile(filepath=str(tmp), copy=True, check_existing=False)


def _cup_report(run: DemoRun, cup: _Cup, fit) -> dict:
    """The report's and results.json's ``cup`` entry."""
    cap, red = cup.cap, cup.red
    return {"description": (f"Sake cup (synthetic body of revolution, rim radius 40 mm) in the paper's "
                            f"sake-cup capture (camera {cap.camera_distance_mm:g} mm at {cap.camera_tilt_deg:g}°, "
                            f"light {cap.light_distance_mm:g} mm at {cap.light_tilt_deg:g}° opposite), "
                            f"{cap.width}² px of {cap.effective_deg_per_px():.4g}°. Red lacquer diffuse colour "
                            f"from the synthetic spectrum under D65: linear RGB "
                            f"({red[0]:.3f}, {red[1]:.3f}, {red[2]:.3f}). The photo is a Cycles render at the true m "
                            f"with every light path (12 bounces, {run.cfg.cup_samples} spp, {cup.photo_seconds:.1f} s); "
                            f"fit-curved's default method ran {fit.method} ({fit.method_reason})."),
            "m_true": cup.m_true, "R_true": SAKE_CUP_R_TRUE, "m_fit": fit.m, "m_stderr": fit.m_stderr,
            "R_from_recovered": fit.R, "R_from_paper": float(regression.PAPER.predict_R(fit.m).R),
            "renders": fit.renders, "fit_seconds": fit.seconds, "verify_rmse_rel": fit.verify_rmse_rel,
            "fit": fit.to_dict(), "capture": cap.to_dict(),
            "photo_png": "plots/sake_cup_photo.png", "profile_png": "plots/sake_cup_profile.png",
            "photo_exr": "data/sake_cup_photo.exr", "mesh": "data/sake_cup.obj",
            "spectrum": "data/red_urushi.csv"}


#: Pixels one tile of the textured sample spans in its demo render.
TEXTURED_TILE_PX = 20


def _textured(run: DemoRun, plots_dir: Path) -> tuple[bpy.types.Scene, dict]:
    """Sub-step 4b: the orange-peel lacquer from its maps (issue 19) beside one material of its mean m, in the
    flat capture: the normal map breaks the highlight up, the uniform material cannot."""
    from ..core.demo import textured

    scan, maps = textured.orange_peel_maps(run.cfg.laser_px, run.cfg.laser_pitch_m, run.out / "data", run.out / "maps")
    scene = _new_scene("Urushi Demo Textured")
    cap = scenes.build_flat_capture(scene, distance_m=run.cfg.distance_m, deg_per_px=run.cfg.deg_per_px,
                                    width=run.cfg.render_px, height=run.cfg.render_px, samples=run.cfg.render_samples)
    m_mean = maps.statistics["m"]["mean"]
    # At its real size a 0.5 mm tile spans 2.5 of these 0.2 mm pixels and shows as moiré; enlarged to
    # TEXTURED_TILE_PX pixels the picture shows what the maps hold (the caption says by how much).
    pixel_m = run.cfg.distance_m * math.tan(math.radians(run.cfg.deg_per_px))
    enlarge = TEXTURED_TILE_PX * pixel_m / maps.size_m[0]
    textured_mat = materials.build_material("Urushi orange peel (maps)", m_mean, maps=str(run.out / "maps"),
                                            maps_uv_unit_m=cap.plane.dimensions.x / enlarge,
                                            provenance={"R": maps.separation["R_micro"], "calibration": "paper",
                                                        "sample": "orange peel (synthetic)", "source_files": [str(scan)]})
    uniform = materials.build_material("Urushi orange peel (one m)", m_mean)
    images = []
    for mat in (uniform, textured_mat):
        cap.plane.data.materials.clear()
        cap.plane.data.materials.append(mat)
        images.append(render.render_to_array(scene)[..., :3].astype(np.float64))
    uniform.use_fake_user = True
    png = plots.montage(images, [f"one m = {m_mean:.3g}", f"maps (normal + m), tile × {enlarge:.3g}"],
                        plots_dir / "textured.png")
    return scene, {"png": str(png.relative_to(run.out)), "maps": "maps/maps.json", "scan": "data/orange_peel.x3p",
                   "rows": textured.summary_rows(maps),
                   "caption": (f"Flat capture ({run.cfg.render_px}² px of {run.cfg.deg_per_px:g}°, pixel "
                               f"{pixel_m * 1e3:.2g} mm): the synthetic orange-peel lacquer as one material of its "
                               "mean m (left) and from its maps (right, urushi maps defaults, m by the paper's "
                               f"eq. 13), the {maps.size_m[0] * 1e3:.2g} mm tile enlarged {enlarge:.3g} times (the "
                               "operator's Scale) so that it spans "
                               f"{TEXTURED_TILE_PX} pixels: the orange peel in the normal map widens the highlight "
                               "and breaks it up, which one m cannot")}


def blender_step(run: DemoRun) -> None:
    """Step 4 (module docstring); fills ``run.blender`` for the report and results.json."""
    started = time.perf_counter()
    clock = run.clock
    out = run.out
    plots_dir = out / "plots"
    plots_dir.mkdir(parents=True, exist_ok=True)

    clock.tick(0.02, f"{len(run.samples)} measured materials")
    mats, material_rows = _measured_materials(run)

    clock.tick(0.05, "flat capture scene (step 2's geometry)")
    flat = _new_scene("Urushi Demo Flat Capture")
    reference = next((s for s in run.samples if s.sample.name == "lacquer C"), run.samples[0])
    scenes.build_flat_capture(flat, distance_m=run.cfg.distance_m, deg_per_px=run.cfg.deg_per_px,
                              width=run.cfg.hdr_px, height=run.cfg.hdr_px, material=mats[reference.sample.name])

    cup = _cup_photo(run, out / "data")
    fit, cup_mat = _cup_fit(run, cup, plots_dir)
    clock.tick(0.5, "sake cup and towel holder: direct light only vs interreflection-aware")
    shot = hdr.read(cup.files["photo"])
    concave = _direct_vs_interreflection("sake cup", cup.scene, cup.cap, cup.built.object, shot, cup.mesh, cup.m_true)
    towel_rows, towel_scene = _towel_holder_rows(run)
    concave += towel_rows
    look, montage, n_renders = _render_montage(run, cup, mats, fit, cup_mat, plots_dir)
    clock.tick(0.95, "orange-peel lacquer from its texture maps")
    textured_scene, textured = _textured(run, plots_dir)
    brushed_scene = _new_scene("Urushi Demo Brushed Lacquer")
    brushed = demo_anisotropic.brushed_lacquer(run, brushed_scene, plots_dir)

    clock.tick(0.97, "saving demo.blend")
    _save_blend(out / "demo.blend", (flat, cup.scene, towel_scene, look, textured_scene, brushed_scene))
    run.warnings.extend(f"sake cup fit: {w}" for w in fit.warnings)
    run.blender = {
        "summary": (f"{len(mats)} materials, sake cup m = {fit.m:.4g} (true {cup.m_true:.4g}), "
                    f"{n_renders} renders, demo.blend"),
        "blender": bpy.app.version_string,
        "materials": material_rows,
        "cup": _cup_report(run, cup, fit),
        "concave": concave,
        "renders": [{"png": str(montage.relative_to(out)),
                     "caption": (f"The cup on a tray of the same material, rendered (Cycles, {run.cfg.render_px}² px, "
                                 f"{run.cfg.render_samples} spp, denoised, {LOOK_VIEW_TRANSFORM} view transform, one "
                                 "exposure for all) with each sample's measured material, glossiest first, and with "
                                 "its own fitted red lacquer: the edges of the softbox and strip reflections in the "
                                 "tray blur as m grows")}],
        "textured": textured,
        "anisotropic": brushed,
        "blend": "demo.blend", "scenes": [flat.name, cup.scene.name, towel_scene.name, look.name, textured_scene.name,
                                          brushed_scene.name],
        "seconds": time.perf_counter() - started,
    }
    clock.tick(1.0, run.blender["summary"])
