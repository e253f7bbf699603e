"""Fitting m to a photo of a curved object with Cycles (paper §6.2): the Blender side.

:func:`fit_curved` runs either method of :mod:`urushi.core.fit.curved` on a capture scene
built by :func:`urushi.addon.scenes.build_capture_scene` (in Blender and on the command line
the dedicated scene of :func:`urushi.addon.scenes.capture_scene`, so nothing of the user's
scene renders):

* ``analytic``: one geometry render (white Lambertian material, ``supersample``² point
  samples per pixel, Normal/Position/Diffuse Direct passes; a second one with more samples
  when the highlight is narrower than the first resolves) → numpy model for any m
  (:class:`urushi.core.fit.curved.SpecularModel`) → fit → one verification render at the final
  m with the simulation plan.
* ``render``: one render per search evaluation (specular-only material with the trial m).

Both render only the plan's border around the highlight, with the plan's bounces,
samples and filter (:func:`urushi.addon.render.apply_plan`).
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable, Optional

import bpy
import numpy as np

from ..core.fit import curved
from ..core.capture import simulation_plan as sp
from ..core.util.errors import UrushiInputError
from ..core.util.progress import ProgressCallback, report
from . import materials, render, scenes

#: Name of the temporary white Lambertian material of the geometry render.
WHITE_NAME = "Urushi Geometry White"
#: Analytic method: samples per pixel axis of the first geometry render, the target bias of m
#: from the pixel quadrature, and the search tolerance on ln m.
FIRST_SUPERSAMPLE = 4
QUADRATURE_BIAS = 1e-4
ANALYTIC_XATOL = 1e-4


def _white_material() -> bpy.types.Material:
    mat = bpy.data.materials.get(WHITE_NAME)
    if mat is None:
        mat = materials.build_material(WHITE_NAME, 0.5, base_color=(1.0, 1.0, 1.0), specular_color=(0.0, 0.0, 0.0))
    return mat


class _MaterialSwap:
    """Give ``obj`` one material for a while and restore its own (undo-safe, no data lost)."""

    def __init__(self, obj: bpy.types.Object, material: bpy.types.Material) -> None:
        self.obj, self.material = obj, material

    def __enter__(self):
        self.saved = list(self.obj.data.materials)
        self.obj.data.materials.clear()
        self.obj.data.materials.append(self.material)
        return self

    def __exit__(self, *exc) -> None:
        self.obj.data.materials.clear()
        for mat in self.saved:
            self.obj.data.materials.append(mat)


def render_geometry(scene: bpy.types.Scene, capture, plan: sp.SimulationPlan, obj: bpy.types.Object,
                    supersample: int = 4) -> curved.Geometry:
    """The analytic method's one geometry render: normals, positions, light visibility.

    Rendered at ``supersample`` × the resolution inside the plan's border, 1 sample per
    sub-pixel with a 0.01 px filter (so each sample sits at its sub-pixel centre), white
    Lambertian material, direct light only.
    """
    if plan.border_px is None:
        raise UrushiInputError("the geometry render needs the plan's border around the highlight")
    geo_plan = plan.with_changes(passes=sp.GEOMETRY_PASSES, samples=1 if plan.light_radius_m == 0 else 16,
                                 max_bounces=0, diffuse_bounces=0, glossy_bounces=0)
    saved_pct = scene.render.resolution_percentage
    try:
        render.apply_plan(scene, geo_plan, filter_width_px=0.01)
        scene.render.resolution_percentage = 100 * int(supersample)
        with _MaterialSwap(obj, _white_material()):
            passes = render.render_passes(scene, sp.GEOMETRY_PASSES)
    finally:
        scene.render.resolution_percentage = saved_pct
    return curved.geometry_from_passes(passes["normal"], passes["position"], passes["diffuse_direct"],
                                       passes["combined"][..., 3], capture, supersample, plan.border_px)


def render_luminance(scene: bpy.types.Scene, plan: sp.SimulationPlan, obj: bpy.types.Object,
                     material: bpy.types.Material) -> np.ndarray:
    """Render the plan's border with ``material`` on ``obj``; (H, W) luminance."""
    render.apply_plan(scene, plan)
    with _MaterialSwap(obj, material):
        return curved.luminance(render.render_passes(scene, ("combined",))["combined"])


def specular_material(m: float, ior: float, existing: Optional[bpy.types.Material] = None) -> bpy.types.Material:
    """Specular-only Cook–Torrance material (black diffuse) with Beckmann m; rebuilt in place."""
    return materials.build_material("Urushi Fit Specular", m, builder="cook-torrance", ior=ior,
                                    base_color=(0.0, 0.0, 0.0), update_existing=existing)


def fit_curved(scene: bpy.types.Scene, capture, obj: Optional[bpy.types.Object], photo: np.ndarray,
               valid: Optional[np.ndarray] = None, *, method: str = "analytic", amplitude: str = "free",
               background: str = "auto", profile: str = "line", ior: float = 1.5, mesh=None,
               concave: Optional[bool] = None, noise_target: float = 0.01, register: bool = False,
               bounds: tuple[float, float] = curved.M_BOUNDS, supersample: Optional[int] = None, calibration=None,
               plan: Optional[sp.SimulationPlan] = None, border_px: Optional[tuple[int, int, int, int]] = None,
               progress: Optional[ProgressCallback] = None, verify: bool = True,
               on_main: Optional[Callable[[Callable[[], Any]], Any]] = None) -> curved.CurvedFit:
    """Fit Beckmann m to ``photo`` (linear, full frame of the capture camera) of ``obj``.

    Parameters
    ----------
    scene, capture, obj
        A capture scene (:func:`urushi.addon.scenes.build_capture_scene`; in Blender the
        dedicated one of :func:`urushi.addon.scenes.capture_scene`: every object of ``scene``
        is in the renders), its description and the object photographed, which must be in
        ``scene``; None takes the object recorded on the scene when it was built
        (:func:`urushi.addon.scenes.capture_object`).
    photo, valid
        (H, W[, 3|4]) linear photo of the capture's size and its valid mask (A = 1).
    method
        ``analytic`` or ``render`` (see the module docstring).
    amplitude, background, profile, register, bounds
        See :func:`urushi.core.fit.curved.fit_profile`.
    mesh, concave
        For the plan's concavity decision (one is needed unless ``plan`` is given).
    noise_target
        The plan's per-pixel noise target relative to the peak.
    plan
        A ready simulation plan (else made from the scene and the photo).
    on_main
        Runs a function that touches Blender data on Blender's main thread and returns its
        result (the modal operator runs the fit in a worker thread and serves these from its
        timer); None calls them directly.
    border_px
        Fit region ``(x0, y0, x1, y1)`` (else found around the highlight, :func:`urushi.core.fit.curved.prepare`);
        a given ``plan`` must render the same region.
    supersample
        Analytic: point samples per pixel along each axis of the geometry render; None
        (default) starts at ``FIRST_SUPERSAMPLE`` and re-renders once with more where the
        fitted highlight is too narrow for a quadrature bias of m below ``QUADRATURE_BIAS``
        (:func:`urushi.core.fit.curved.supersample_for`).
    verify
        Analytic: end with the verification render at the plan's samples (its time is
        reported as ``seconds_verify``); False skips it (``verify_rmse_rel`` is then None).
    """
    if method not in curved.METHODS:
        raise UrushiInputError(f"method {method!r}: use one of {', '.join(curved.METHODS)}")
    obj = obj if obj is not None else scenes.capture_object(scene)
    if obj is None or obj.name not in scene.objects:
        raise UrushiInputError(f"scene '{scene.name}' has no capture object to fit: build the capture scene first")
    started = time.perf_counter()
    main = on_main or (lambda fn: fn())
    img = np.asarray(photo)
    if img.shape[:2] != (capture.height, capture.width):
        raise UrushiInputError(f"the photo is {img.shape[1]} x {img.shape[0]} px but the capture camera is "
                               f"{capture.width} x {capture.height}; give --width/--height of the photo")
    meas = curved.prepare(img, valid, border_px=border_px)
    report(progress, 0.02, f"highlight at ({meas.peak_xy[0]:.1f}, {meas.peak_xy[1]:.1f}) px, region {meas.border_px}")
    if plan is None:
        variance = sp.single_sample_variance(meas.image, capture)
        plan = sp.make_plan(capture, mesh, concave=concave if mesh is None else None,
                            has_diffuse_floor=meas.has_diffuse_floor, noise_target=noise_target,
                            variance=variance, peak=meas.peak - meas.floor, border_px=meas.border_px)
    warnings: list[str] = []
    seconds_verify = 0.0
    s = 0
    white = curved.white_reference(capture) if amplitude == "absolute" else None
    renders = 0
    need_lambert = (background == "diffuse") or (background == "auto" and meas.has_diffuse_floor)
    if method == "analytic":
        if plan.glossy_bounces > 0:
            warnings.append("the plan found glossy interreflection, which the analytic model (direct light only) "
                            "leaves out; compare with --method render")
        s = supersample or FIRST_SUPERSAMPLE
        search_bounds = bounds
        while True:
            report(progress, 0.05, f"geometry render ({s}x{s} samples per pixel: normals, positions, visibility)")
            geom = main(lambda: render_geometry(scene, capture, plan, obj, s))
            renders += 1
            spec = geom.specular_model(ior)
            # Each evaluation costs ~1 ms, so the search runs to 1e-4 in ln m, not the render's 2e-3.
            fit = curved.fit_profile(meas, spec, lambert=geom.lambert() if need_lambert else None,
                                     amplitude=amplitude, background=background, profile=profile, white=white,
                                     bounds=search_bounds, xatol=ANALYTIC_XATOL, register=register,
                                     progress=_scaled(progress, 0.1, 0.85))
            # Samples per pixel from the lobe's width in pixels at the fitted m, for a quadrature
            # bias below QUADRATURE_BIAS (a highlight narrower than a pixel needs more).
            needed = curved.supersample_for(curved.pixel_footprint(geom, fit.m), QUADRATURE_BIAS)
            if supersample or needed <= s:
                break
            s = needed
            # The first fit's bias is a few % at most: search near it.
            search_bounds = (max(bounds[0], fit.m / 1.25), min(bounds[1], fit.m * 1.25))
        verify_rmse = None
        if verify:
            report(progress, 0.9, f"verification render at m = {fit.m:.5g}")
            t_verify = time.perf_counter()
            check = main(lambda: render_luminance(scene, plan, obj, specular_material(fit.m, ior)))
            seconds_verify = time.perf_counter() - t_verify
            renders += 1
            verify_rmse = curved.verify(check, spec(fit.m))
            if verify_rmse > 3.0 * noise_target:
                warnings.append(f"the verification render differs from the analytic model by {100 * verify_rmse:.1f} % "
                                "of the peak (more than 3x the noise target); prefer --method render for this scene")
    else:
        mat = main(lambda: specular_material(0.01, ior))
        lambert = None
        if need_lambert:
            lambert = main(lambda: render_luminance(scene, plan, obj, _white_material()))
            renders += 1
        count = [renders]

        def model(m: float) -> np.ndarray:
            count[0] += 1
            return main(lambda: (specular_material(m, ior, existing=mat), render_luminance(scene, plan, obj, mat))[1])

        fit = curved.fit_profile(meas, model, lambert=lambert, amplitude=amplitude, background=background,
                                 profile=profile, white=white, bounds=bounds, register=register,
                                 curvature_step=None, progress=_scaled(progress, 0.05, 0.95))
        renders = count[0]
        verify_rmse = None
    report(progress, 1.0, f"m = {fit.m:.5g} ({renders} renders)")
    return curved.make_result(fit, method=method, amplitude=amplitude, renders=renders,
                              seconds=time.perf_counter() - started, plan=plan.to_dict(),
                              verify_rmse_rel=verify_rmse, calibration=calibration, warnings=warnings,
                              seconds_verify=seconds_verify, supersample=s if method == "analytic" else 0)


def _scaled(progress: Optional[ProgressCallback], lo: float, hi: float) -> Optional[ProgressCallback]:
    if progress is None:
        return None
    return lambda f, msg: progress(lo + (hi - lo) * f, msg)
