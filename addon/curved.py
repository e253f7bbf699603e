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
* ``interreflection``: the analytic fit on one 4 × 4 geometry render, then an all-paths render at
  its m (the plan's bounces); the render minus the analytic model there is held fixed, then linear
  in ln m through the last two renders, while the analytic part is refitted; re-rendered at the
  refit m while it moves (:mod:`urushi.core.fit.curved.interreflection`). ≤ 4 renders.
* ``auto`` (default): ``interreflection`` where the plan found glossy interreflection inside
  the fit region, else ``analytic``.
* ``render``: one render per search evaluation (specular-only material with the trial m),
  started from the analytic m (one geometry render): three renders around it and one at the
  parabola's vertex (:func:`urushi.core.fit.curved.bracket_log_m`), or the whole interval by Brent
  when that bracket does not hold (reported). ``bracket=False`` always runs Brent.

Every render is logged (:class:`urushi.core.fit.curved.RenderRecord`: what, m, samples, seconds).

Both render only the plan's border around the highlight, with the plan's bounces,
samples and filter (:func:`urushi.addon.render.apply_plan`).
"""

from __future__ import annotations

import dataclasses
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


class _Renders:
    """The fit's renders, on Blender's main thread (``main``), each logged as a RenderRecord."""

    def __init__(self, main: Callable[[Callable[[], Any]], Any], scene: bpy.types.Scene, capture,
                 plan: sp.SimulationPlan, obj: bpy.types.Object) -> None:
        self.main, self.scene, self.capture, self.plan, self.obj = main, scene, capture, plan, obj
        self.log: list[curved.RenderRecord] = []

    def _timed(self, kind: str, m: Optional[float], samples: int, supersample: int, fn: Callable[[], Any]) -> Any:
        started = time.perf_counter()
        out = self.main(fn)
        self.log.append(curved.RenderRecord(kind, m, int(samples), time.perf_counter() - started, supersample))
        return out

    def geometry(self, supersample: int, border_px: Optional[tuple[int, int, int, int]] = None) -> curved.Geometry:
        """The geometry render, inside the plan's border (or ``border_px`` when the plan renders the frame)."""
        plan = self.plan if self.plan.border_px is not None else self.plan.with_changes(border_px=border_px)
        samples = 1 if plan.light_radius_m == 0 else 16
        return self._timed("geometry", None, samples, supersample,
                           lambda: render_geometry(self.scene, self.capture, plan, self.obj, supersample))

    def lambert(self) -> np.ndarray:
        return self._timed("lambert", None, self.plan.samples, 1,
                           lambda: render_luminance(self.scene, self.plan, self.obj, _white_material()))

    def all_paths(self, m: float, ior: float, samples: int) -> tuple[np.ndarray, np.ndarray]:
        """(H, W) luminance of the specular material at m with the plan's bounces and ``samples``, and of
        its part that reached the camera after more than one reflection (Glossy Indirect × Glossy Color)."""
        plan = self.plan.with_changes(passes=("combined", "glossy_indirect", "glossy_color"), samples=int(samples))

        def run() -> tuple[np.ndarray, np.ndarray]:
            render.apply_plan(self.scene, plan)
            with _MaterialSwap(self.obj, specular_material(m, ior)):
                out = render.render_passes(self.scene, plan.passes)
            # Cycles splits light from colour: the indirect glossy radiance is light x colour (Fresnel).
            return (curved.luminance(out["combined"]),
                    curved.luminance(out["glossy_indirect"] * out["glossy_color"]))
        return self._timed("all paths", float(m), plan.samples, 1, run)

    def specular(self, kind: str, m: float, ior: float, existing: Optional[bpy.types.Material] = None) -> np.ndarray:
        def run() -> np.ndarray:
            return render_luminance(self.scene, self.plan, self.obj, specular_material(m, ior, existing=existing))
        return self._timed(kind, float(m), self.plan.samples, 1, run)


def fit_curved(scene: bpy.types.Scene, capture, obj: Optional[bpy.types.Object], photo: np.ndarray,
               valid: Optional[np.ndarray] = None, *, method: str = "auto", amplitude: str = "free",
               background: str = "auto", profile: str = "line", ior: float = 1.5, mesh=None,
               concave: Optional[bool] = None, noise_target: float = 0.01, register: bool = False,
               bounds: tuple[float, float] = curved.M_BOUNDS, supersample: Optional[int] = None, calibration=None,
               plan: Optional[sp.SimulationPlan] = None, border_px: Optional[tuple[int, int, int, int]] = None,
               progress: Optional[ProgressCallback] = None, verify: bool = True, bracket: bool = True,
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
        ``auto`` (default: ``interreflection`` where the plan finds glossy interreflection inside
        the fit region, else ``analytic``; the reason is ``method_reason``), ``analytic``,
        ``interreflection`` or ``render`` (see the module docstring).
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
    bracket
        Render method: start from the analytic m (default, 5 renders where it holds); False
        searches the whole interval by Brent (10–13 renders).
    """
    if method not in curved.METHODS:
        raise UrushiInputError(f"method {method!r}: use one of {', '.join(curved.METHODS)}")
    started = time.perf_counter()
    obj, meas = _object_and_measurement(scene, capture, obj, photo, valid, border_px)
    report(progress, 0.02, f"highlight at ({meas.peak_xy[0]:.1f}, {meas.peak_xy[1]:.1f}) px, region {meas.border_px}")
    if plan is None:
        variance = sp.single_sample_variance(meas.image, capture)
        plan = sp.make_plan(capture, mesh, concave=concave if mesh is None else None,
                            has_diffuse_floor=meas.has_diffuse_floor, noise_target=noise_target,
                            variance=variance, peak=meas.peak - meas.floor, border_px=meas.border_px)
    method, why = curved.choose_method(method, plan.glossy_bounces, plan.reasons.get("bounces", ""))
    report(progress, 0.04, f"method {method} ({why})")
    job = _Job(renders=_Renders(on_main or (lambda fn: fn()), scene, capture, plan, obj), meas=meas, ior=ior,
               need_lambert=(background == "diffuse") or (background == "auto" and meas.has_diffuse_floor),
               bounds=bounds, opts=dict(amplitude=amplitude, background=background, profile=profile, register=register,
                                        white=curved.white_reference(capture) if amplitude == "absolute" else None),
               extra={"warnings": [], "method_reason": why}, progress=progress, supersample=supersample,
               verify=verify, noise_target=noise_target, bracket=bracket)
    fit = _METHOD_RUNNERS[method](job)
    report(progress, 1.0, f"m = {fit.m:.5g} ({len(job.renders.log)} renders)")
    return curved.make_result(fit, method=method, amplitude=amplitude, renders=len(job.renders.log),
                              seconds=time.perf_counter() - started, plan=plan.to_dict(), calibration=calibration,
                              render_log=job.renders.log, **job.extra)


def _object_and_measurement(scene: bpy.types.Scene, capture, obj: Optional[bpy.types.Object], photo: np.ndarray,
                            valid: Optional[np.ndarray], border_px: Optional[tuple[int, int, int, int]]
                            ) -> tuple[bpy.types.Object, curved.Measurement]:
    """The object to fit (given or the scene's capture object) and the photo's measurement; refuses a
    scene without one or a photo of another size than the camera's."""
    obj = obj if obj is not None else scenes.capture_object(scene)
    if obj is None or obj.name not in scene.objects:
        raise UrushiInputError(f"scene '{scene.name}' has no capture object to fit: build the capture scene first")
    img = np.asarray(photo)
    if img.shape[:2] != (capture.height, capture.width):
        raise UrushiInputError(f"the photo is {img.shape[1]} x {img.shape[0]} px but the capture camera is "
                               f"{capture.width} x {capture.height}; give --width/--height of the photo")
    return obj, curved.prepare(img, valid, border_px=border_px)


@dataclasses.dataclass
class _Job:
    """One fit's inputs for a method runner; ``extra`` collects what :func:`curved.make_result` reports."""

    renders: _Renders
    meas: curved.Measurement
    ior: float
    need_lambert: bool
    bounds: tuple[float, float]
    opts: dict
    extra: dict
    progress: Optional[ProgressCallback]
    supersample: Optional[int]
    verify: bool
    noise_target: float
    bracket: bool


def _run_analytic(job: _Job) -> curved.ProfileFit:
    """The analytic method, then the verification render (``job.verify``)."""
    warnings = job.extra["warnings"]
    if job.renders.plan.glossy_bounces > 0:
        warnings.append("the plan found glossy interreflection, which the analytic model (direct light "
                        "only) leaves out; use --method auto or interreflection (or render)")
    fit, spec, job.extra["supersample"], _ = _analytic(job.renders, job.meas, job.ior, job.need_lambert, job.bounds,
                                                       job.supersample, job.opts, _scaled(job.progress, 0.1, 0.85))
    if job.verify:
        report(job.progress, 0.9, f"verification render at m = {fit.m:.5g}")
        check = job.renders.specular("verification", fit.m, job.ior)
        job.extra["seconds_verify"] = job.renders.log[-1].seconds
        rmse = job.extra["verify_rmse_rel"] = curved.verify(check, spec(fit.m))
        if rmse > 3.0 * job.noise_target:
            warnings.append(f"the verification render differs from the analytic model by {100 * rmse:.1f} % of "
                            "the peak (more than 3x the noise target); prefer --method render for this scene")
    return fit


def _run_interreflection(job: _Job) -> curved.ProfileFit:
    fit, job.extra["indirect_share"], job.extra["supersample"] = _interreflection(
        job.renders, job.meas, job.ior, job.need_lambert, job.bounds, job.opts, job.extra["warnings"],
        _scaled(job.progress, 0.1, 0.95))
    return fit


def _run_render(job: _Job) -> curved.ProfileFit:
    fit, job.extra["search"] = _render_method(job.renders, job.meas, job.ior, job.need_lambert, job.bounds,
                                              job.bracket, job.opts, job.progress)
    return fit


def _analytic(renders: _Renders, meas: curved.Measurement, ior: float, need_lambert: bool,
              bounds: tuple[float, float], supersample: Optional[int], opts: dict,
              progress: Optional[ProgressCallback]
              ) -> tuple[curved.ProfileFit, curved.SpecularModel, int, curved.Geometry]:
    """Geometry render(s) and the numpy fit; (fit, its specular model, samples per pixel axis used, geometry)."""
    s = supersample or FIRST_SUPERSAMPLE
    search_bounds = bounds
    while True:
        report(progress, 0.0, f"geometry render ({s}x{s} samples per pixel: normals, positions, visibility)")
        geom = renders.geometry(s, meas.border_px)
        spec = geom.specular_model(ior)
        # Each evaluation costs ~1 ms, so the search runs to 1e-4 in ln m, not the render's 2e-3.
        fit = curved.fit_profile(meas, spec, lambert=geom.lambert() if need_lambert else None, bounds=search_bounds,
                                 xatol=ANALYTIC_XATOL, progress=progress, **opts)
        # Samples per pixel from the lobe's width in pixels at the fitted m, for a quadrature
        # bias below QUADRATURE_BIAS (a highlight narrower than a pixel needs more).
        needed = curved.supersample_for(curved.pixel_footprint(geom, fit.m), QUADRATURE_BIAS)
        if supersample or needed <= s:
            return fit, spec, s, geom
        s = needed
        # The first fit's bias is a few % at most: search near it.
        search_bounds = (max(bounds[0], fit.m / 1.25), min(bounds[1], fit.m * 1.25))


def _interreflection(renders: _Renders, meas: curved.Measurement, ior: float, need_lambert: bool,
                     bounds: tuple[float, float], opts: dict, warnings: list[str],
                     progress: Optional[ProgressCallback]) -> tuple[curved.ProfileFit, float, int]:
    """Analytic direct light + a rendered correction (``core.fit.curved.interreflection``).

    One 4 × 4 geometry render and its analytic fit (m₀, direct only); an all-paths render at m₀
    with the plan's bounces; refit ``S_direct(m) + Δ(m)`` with Δ = render − S_direct held fixed,
    then linear in ln m through the last two renders; render again at the refit m while it
    moved (:func:`urushi.core.fit.curved.converged`). Returns (fit, indirect share in the fitted
    region at the last render, s).
    """
    fit, spec, s, geom = _analytic(renders, meas, ior, need_lambert, bounds, FIRST_SUPERSAMPLE, opts, progress)
    lambert = geom.lambert() if need_lambert else None
    plan = renders.plan
    # One sample's scatter in each pixel, from the geometry's sub-samples: the renders' samples and noise.
    scatter = spec.sample_variance(fit.m)
    samples = curved.correction_samples(scatter, float(np.max(spec(fit.m))), plan.noise_target, plan.samples)
    if samples > plan.samples:
        warnings.append(f"interreflection: {samples} samples per render instead of the plan's {plan.samples}: "
                        "the highlight has texture below a pixel")
    points: list[tuple[float, np.ndarray, float]] = []
    m_render = fit.m
    for k in range(curved.INDIRECT_ROUNDS):
        report(progress, 0.3 + 0.2 * k, f"all-paths render {k + 1} at m = {m_render:.5g} ({samples} samples)")
        total, indirect = renders.all_paths(m_render, ior, samples)
        points.append((m_render, total - spec(m_render), curved.render_noise(scatter, samples)))
        correction = curved.Correction(tuple(points[-2:]))
        fit = curved.fit_profile(meas, curved.WithIndirect(spec, correction), lambert=lambert, bounds=bounds,
                                 xatol=ANALYTIC_XATOL, progress=progress, **opts)
        if curved.converged(fit.m, fit.m_stderr, [p[0] for p in points]):
            break
        move = min(abs(math.log(fit.m / p[0])) for p in points)
        m_render = fit.m
    else:
        warnings.append(f"interreflection: m still moved {100 * move:.2g} % after "
                        f"{curved.INDIRECT_ROUNDS} all-paths renders; --method render searches with renders only")
    # σ(m) also counts the correction's Monte-Carlo noise, in photo units (× the amplitude A).
    noise = correction.noise(fit.m) * abs(float(fit.coef[0]))
    fit = dataclasses.replace(fit, m_stderr=curved.stderr_with_render_noise(fit.m_stderr, fit.rmse, noise))
    return fit, curved.indirect_share(indirect, total - indirect), s


def _render_method(renders: _Renders, meas: curved.Measurement, ior: float, need_lambert: bool,
                   bounds: tuple[float, float], bracket: bool, opts: dict,
                   progress: Optional[ProgressCallback]) -> tuple[curved.ProfileFit, str]:
    """A render per evaluation, started from the analytic m when ``bracket``; (fit, how m was searched)."""
    start = None
    if bracket:
        # The analytic m of one 4x4 geometry render (no re-render, no verification): a start within
        # a few % wherever the analytic model holds, so 4 renders find the render method's minimum.
        report(progress, 0.05, "analytic start: geometry render")
        geom = renders.geometry(FIRST_SUPERSAMPLE, meas.border_px)
        start = curved.fit_profile(meas, geom.specular_model(ior), lambert=geom.lambert() if need_lambert else None,
                                   bounds=bounds, xatol=ANALYTIC_XATOL, **opts).m
    lambert = renders.lambert() if need_lambert else None
    mat = renders.main(lambda: specular_material(0.01, ior))
    fit = curved.fit_profile(meas, lambda m: renders.specular("specular", m, ior, existing=mat), lambert=lambert,
                             bounds=bounds, curvature_step=None, start=start,
                             progress=_scaled(progress, 0.1, 0.95), **opts)
    if not bracket:
        return fit, "brent"
    fell_back = any("searched the whole interval" in w for w in fit.warnings)
    return fit, "bracket, then brent" if fell_back else "bracket"


#: The methods fit_curved dispatches to (``auto`` is resolved to one of them by the plan).
_METHOD_RUNNERS: dict[str, Callable[[_Job], curved.ProfileFit]] = {
    "analytic": _run_analytic, "interreflection": _run_interreflection, "render": _run_render}


def _scaled(progress: Optional[ProgressCallback], lo: float, hi: float) -> Optional[ProgressCallback]:
    if progress is None:
        return None
    return lambda f, msg: progress(lo + (hi - lo) * f, msg)
