"""Curved-object fit on Cycles renders of known Beckmann m (reduced; full sweep in benchmarks/bench_curved.py)."""

from __future__ import annotations

import numpy as np
import pytest

import bpy  # noqa: E402  (required: tests/bpy fail loudly without it)

from urushi.addon import curved as fit, render, scenes  # noqa: E402
from urushi.core.capture import description as capture, simulation_plan as sp
from urushi.core.fit import curved  # noqa: E402
from urushi.core.synthetic import shapes  # noqa: E402

CAP = capture.preset("sake-cup", width=96, height=96)
M_TRUE = 0.02


def _photo(scene, obj, plan, m=M_TRUE, samples=64):
    """A 'photo': the Cycles render of the object with Beckmann m, zero outside the rendered box."""
    render.apply_plan(scene, plan.with_changes(samples=samples))
    with fit._MaterialSwap(obj, fit.specular_material(m, 1.5)):
        img = render.render_passes(scene)["combined"]
    full = np.zeros((CAP.height, CAP.width, 4), np.float32)
    if plan.border_px is None:
        return img
    x0, y0, x1, y1 = plan.border_px
    full[y0:y1, x0:x1] = img
    return full


@pytest.mark.parametrize("shape", ["sphere", "cylinder"])
def test_both_methods_recover_m_within_3_percent(empty_scene, shape) -> None:
    mesh = shapes.sphere(0.02, 64, 128) if shape == "sphere" else shapes.cylinder(0.02, 0.06, 192, 2)
    built = scenes.build_capture_scene(empty_scene, CAP, mesh=mesh)
    box = sp.make_plan(CAP, concave=False, border_px=(8, 24, 40, 56))
    photo = _photo(empty_scene, built.object, box)
    results = {}
    for method in ("analytic", "render"):
        res = fit.fit_curved(empty_scene, CAP, built.object, photo[..., :3], mesh=mesh, method=method)
        results[method] = res
        assert res.m == pytest.approx(M_TRUE, rel=0.03), (method, res.m)
        assert res.plan["glossy_bounces"] == 0
    a, r = results["analytic"], results["render"]
    # issue 21: on a convex object the default (auto) is today's analytic fit: same m, same renders.
    auto = fit.fit_curved(empty_scene, CAP, built.object, photo[..., :3], mesh=mesh)
    assert auto.method == "analytic" and auto.m == a.m and auto.m_stderr == a.m_stderr
    assert [(e.kind, e.samples) for e in auto.render_log] == [(e.kind, e.samples) for e in a.render_log]
    # issue 17: the render method starts from the analytic m: 1 geometry + 4 specular renders.
    print("\n", [(e.kind, e.m) for e in r.render_log])
    assert a.renders == 2 and [e.kind for e in a.render_log] == ["geometry", "verification"]
    assert r.search == "bracket" and r.renders <= 5 and r.renders == len(r.render_log)
    assert [e.kind for e in r.render_log] == ["geometry"] + ["specular"] * 4
    assert [e.m for e in r.render_log[1:]] == [e.m for e in r.evaluations]
    assert all(e.seconds > 0 and e.samples > 0 for e in r.render_log)
    assert len(r.evaluations) == 4 and all(e.m > 0 for e in r.evaluations)
    assert a.verify_rmse_rel < 0.02
    # m = 0.02 spans a few pixels here (ρ ≈ 0.55): the first 4×4-sample geometry suffices.
    assert a.supersample == 4 and r.supersample == 0
    # The analytic method is faster because it renders less (its speed-up is timed in
    # benchmarks/bench_curved.py, not asserted here: a shared machine makes wall clocks flaky).
    assert a.renders < r.renders
    print(f"\n{shape}: analytic m={a.m:.5f} in {a.seconds:.2f} s ({a.renders} renders), "
          f"render m={r.m:.5f} in {r.seconds:.2f} s ({r.renders} renders): ratio {r.seconds / a.seconds:.1f}x")


def test_plan_render_agrees_with_all_effects_and_is_faster(empty_scene) -> None:
    mesh = shapes.sphere(0.02, 64, 128)
    built = scenes.build_capture_scene(empty_scene, CAP, mesh=mesh)
    mat = fit.specular_material(M_TRUE, 1.5)
    probe = _photo(empty_scene, built.object, sp.make_plan(CAP, concave=False, border_px=(8, 24, 40, 56)), samples=16)
    meas = curved.prepare(probe[..., :3])
    plan = sp.make_plan(CAP, mesh, variance=sp.single_sample_variance(meas.image, CAP), peak=meas.peak,
                        border_px=meas.border_px, noise_target=0.01)
    reference = sp.all_effects_plan(CAP, plan.samples)
    images = {}
    for name, p in (("plan", plan), ("all", reference)):
        render.apply_plan(empty_scene, p)
        with fit._MaterialSwap(built.object, mat):
            images[name] = curved.luminance(render.render_passes(empty_scene)["combined"])
    x0, y0, x1, y1 = plan.border_px
    diff = images["plan"] - images["all"][y0:y1, x0:x1]
    rms = float(np.sqrt(np.mean(diff ** 2))) / float(images["all"].max())
    assert rms <= plan.noise_target, rms
    # Faster by doing less (the time itself is in benchmarks/, not asserted on a shared machine):
    # fewer pixels × samples, and no more bounces of any kind than the reference.
    assert images["plan"].size * plan.samples < images["all"].size * reference.samples
    assert images["plan"].shape == (y1 - y0, x1 - x0)
    for bounces in ("max_bounces", "diffuse_bounces", "glossy_bounces", "transmission_bounces"):
        assert getattr(plan, bounces) <= getattr(reference, bounces)
    assert plan.max_bounces < reference.max_bounces


def test_grooves_switch_bounces_on_and_change_the_answer(empty_scene) -> None:
    # Sub-pixel 90° V-grooves along X (0.5 mm pitch, 30 % flat land; 2.4 mm pixels) under the
    # co-located flat capture: each groove returns light by two wall reflections (a rotation
    # of 180° about X), so its second-bounce lobe lands in the same pixels as the lands'
    # direct lobe, but wider (two rough reflections). Direct light only must then widen m.
    # (Resolved grooves do not do this: their second bounce falls on pixels the direct model
    # predicts dark whatever m, so only the residual grows; see docs/capture.md.)
    cap = capture.preset("flat", width=40, height=40, deg_per_px=0.12)
    mesh = shapes.v_grooved_plate(0.16, 0.16, 0.5e-3, land_fraction=0.3)
    plan = sp.make_plan(cap, mesh)
    assert plan.glossy_bounces > 0 and "second glossy reflection" in plan.reasons["bounces"]
    built = scenes.build_capture_scene(empty_scene, cap, mesh=mesh)
    m_true = 0.02
    render.apply_plan(empty_scene, plan.with_changes(samples=256))  # the photo has the interreflections
    with fit._MaterialSwap(built.object, fit.specular_material(m_true, 1.5)):
        photo = render.render_passes(empty_scene)["combined"][..., :3]
    planned = plan.with_changes(samples=64)
    direct = planned.with_changes(glossy_bounces=0, max_bounces=0)
    kw = dict(method="render", profile="mask", border_px=(0, 0, cap.width, cap.height))
    with_b = fit.fit_curved(empty_scene, cap, built.object, photo, plan=planned, **kw)
    without = fit.fit_curved(empty_scene, cap, built.object, photo, plan=direct, **kw)
    err_b, err_0 = abs(with_b.m / m_true - 1), abs(without.m / m_true - 1)
    assert err_b < 0.03, with_b.m
    # Direct light only explains the photo worse and its m is measurably off.
    assert without.rmse > 1.4 * with_b.rmse
    assert err_0 > 0.02 and err_0 > 2.0 * err_b and without.m > with_b.m
    print(f"\nV-grooves: m = {with_b.m:.5f} (rmse {with_b.rmse_rel:.4f} of peak) with {planned.glossy_bounces} "
          f"glossy bounces, {without.m:.5f} (rmse {without.rmse_rel:.4f}) with direct light only (true {m_true})")
    # issue 21: the default (auto) picks the interreflection-aware method here: analytic direct light
    # plus the rendered indirect light (Glossy Indirect x Glossy Color), a few renders, not one per step.
    auto = fit.fit_curved(empty_scene, cap, built.object, photo, plan=planned, profile="mask",
                          border_px=(0, 0, cap.width, cap.height), method="auto")
    err_i = abs(auto.m / m_true - 1)
    print(f"interreflection: m = {auto.m:.5f} ({auto.renders} renders, indirect share {auto.indirect_share:.3f}, "
          f"{auto.seconds:.2f} s); render m = {with_b.m:.5f} ({with_b.renders} renders, {with_b.seconds:.2f} s)")
    assert auto.method == "interreflection" and "glossy reflection" in auto.method_reason
    assert auto.renders <= 4 and "all paths" in [e.kind for e in auto.render_log]
    # One 4x4 geometry render: the rendered correction absorbs the coarse quadrature (no s = 24 re-render).
    assert [e.kind for e in auto.render_log][0] == "geometry" and auto.supersample == 4
    # Its renders' samples: the plan's or more, from the scatter of the geometry's sub-samples inside a
    # pixel (the grooves are texture below a pixel, which the plan's gradient rule does not see).
    spp = {e.samples for e in auto.render_log if e.kind == "all paths"}
    assert len(spp) == 1 and spp.pop() >= planned.samples
    # ~19 % of the light here has bounced twice (an all-paths minus a direct-only render says the same).
    assert 0.1 < auto.indirect_share < 0.3
    # Measured +0.05 % at the samples it chose (−0.45 % at the given 64 spp; render method −0.4 %, analytic
    # direct only −2.0 %): the rendered correction absorbs the indirect light and the analytic model's
    # error on facets far below a pixel.
    assert err_i < 0.01


def test_bowl_auto_runs_analytic_when_its_interreflections_miss_the_fit_region(empty_scene) -> None:
    """issue 21: a bowl's inside reflects onto itself, but not inside the highlight's border; the plan
    says so and auto keeps the analytic method, which recovers m (all-paths photo)."""
    theta = np.linspace(0.0, np.pi / 2, 24)
    bowl = shapes.revolve(0.02 * np.sin(theta), 0.02 * (1 - np.cos(theta)), 96, name="bowl")
    built = scenes.build_capture_scene(empty_scene, CAP, mesh=bowl)
    render.apply_plan(empty_scene, sp.all_effects_plan(CAP, 128))
    with fit._MaterialSwap(built.object, fit.specular_material(M_TRUE, 1.5)):
        photo = render.render_passes(empty_scene)["combined"][..., :3]
    res = fit.fit_curved(empty_scene, CAP, built.object, photo, mesh=bowl)
    assert res.method == "analytic" and "outside the fitted region" in res.method_reason
    assert res.m == pytest.approx(M_TRUE, rel=0.01) and res.renders == 2
    assert res.plan["concave_fraction"] > 0


def test_towel_holder_front_recovers_m_with_the_default_method(empty_scene) -> None:
    """issue 21: the towel holder (grooved concave front, convex back) in the paper's towel-holder capture
    (camera 300 mm, light 1160 mm, 0.0246°/px; 96² px about the centre), photo with every light path at
    the paper's m = 0.030: the default method is within 1 %, its renders and reason reported."""
    cap = capture.preset("towel-holder", width=96, height=96)
    mesh = shapes.towel_holder()
    built = scenes.build_capture_scene(empty_scene, cap, mesh=mesh)
    render.apply_plan(empty_scene, sp.all_effects_plan(cap, 64))
    empty_scene.cycles.seed = 7
    with fit._MaterialSwap(built.object, fit.specular_material(0.03, 1.5)):
        photo = render.render_passes(empty_scene)["combined"][..., :3]
    res = fit.fit_curved(empty_scene, cap, built.object, photo, mesh=mesh)
    assert res.m == pytest.approx(0.03, rel=0.01), res.m
    assert res.method_reason.startswith("auto") and res.renders == len(res.render_log) <= 4
    # σ(m) counts the rendered correction's noise (measured 1.0 %, the error −0.05 %): conservative, not tiny.
    assert res.method in ("analytic", "interreflection") and res.m_stderr < 0.02 * res.m
    back = shapes.towel_holder(side="back")
    assert sp.make_plan(cap, back).glossy_bounces == 0      # the convex back: direct light only


def test_cli_fits_several_photos_in_one_call(empty_scene, tmp_path, capfd) -> None:
    """issue 17: `fit-curved --hdr A B`: Blender and the scene once, one result per photo, in order."""
    import json

    from urushi.cli import main
    from urushi.core.capture import mesh_io
    from urushi.core.hdr.io import HDRImage

    mesh = shapes.sphere(0.02, 48, 96)
    built = scenes.build_capture_scene(empty_scene, CAP, mesh=mesh)
    box = sp.make_plan(CAP, concave=False, border_px=(8, 24, 40, 56))
    paths = []
    for m in (0.02, 0.03):
        rgba = _photo(empty_scene, built.object, box, m=m, samples=32)
        image = HDRImage(rgb=rgba[..., :3].copy(), valid=np.ones(rgba.shape[:2], bool),
                         variance=np.full(rgba.shape[:2] + (3,), np.nan, np.float32), meta={})
        paths.append(str(image.write(tmp_path / f"cup_{m:g}.exr", variance=False)))
    obj = mesh_io.write_obj(mesh, tmp_path / "sphere.obj", units="m")
    capfd.readouterr()
    assert main(["fit-curved", "--hdr", *paths, "--mesh", str(obj), "--mesh-units", "m", "--preset", "sake-cup",
                 "--width", "96", "--height", "96", "--json"]) == 0
    out = json.loads(capfd.readouterr().out)
    assert out["count"] == 2 and [r["image"] for r in out["results"]] == paths
    for r, m in zip(out["results"], (0.02, 0.03)):
        assert r["m"] == pytest.approx(m, rel=0.03)
