"""core.capture.simulation_plan: each decision of the plan, from the scene and the measurement."""

from __future__ import annotations

import math

import numpy as np
import pytest

from urushi.core.capture import description as capture, simulation_plan as sp
from urushi.core.util.errors import UrushiInputError
from urushi.core.synthetic import shapes

SAKE = capture.preset("sake-cup")


@pytest.mark.parametrize("mesh", [shapes.sphere(0.02, 24, 48), shapes.cylinder(0.02, 0.05, 64, 2)],
                         ids=["sphere", "cylinder"])
def test_convex_objects_get_direct_light_only(mesh) -> None:
    plan = sp.make_plan(SAKE, mesh)
    assert plan.concave_fraction == 0.0
    assert (plan.max_bounces, plan.glossy_bounces, plan.diffuse_bounces) == (0, 0, 0)
    assert "convex" in plan.reasons["bounces"]


@pytest.mark.parametrize("mesh", [shapes.grooved_plate(), shapes.sake_cup(n_profile=24, n_around=48),
                                  shapes.v_grooved_plate(0.16, 0.16, 0.5e-3, 0.3)],
                         ids=["grooved", "cup", "fine-v-grooves"])
def test_concave_objects_get_glossy_bounces(mesh) -> None:
    plan = sp.make_plan(SAKE, mesh)
    assert plan.concave_fraction > 0.0
    assert plan.glossy_bounces == sp.INTERREFLECTION_GLOSSY_BOUNCES and plan.max_bounces >= plan.glossy_bounces
    assert "glossy" in plan.reasons["bounces"]


def test_fixed_decisions_and_their_reasons() -> None:
    plan = sp.make_plan(SAKE, concave=False, border_px=(10, 20, 42, 60))
    assert not plan.caustics_reflective and not plan.caustics_refractive
    assert not plan.denoise and not plan.motion_blur
    assert plan.pixel_filter == "BOX" and plan.filter_width_px == 1.0
    assert plan.passes == ("combined",)
    assert plan.border_px == (10, 20, 42, 60)
    assert plan.light_radius_m == 0.0 and "point light" in plan.reasons["light_radius"]
    assert set(plan.reasons) >= {"bounces", "diffuse", "caustics", "denoise", "pixel_filter", "passes",
                                 "border", "light_radius", "samples"}
    d = plan.to_dict()
    assert d["border_px"] == [10, 20, 42, 60] and isinstance(d["reasons"], dict)
    geo = sp.make_plan(SAKE, concave=False, geometry_passes=True)
    assert set(geo.passes) == {"combined", "normal", "position", "diffuse_direct"}


def test_diffuse_only_with_a_diffuse_floor_and_sphere_light_radius() -> None:
    assert not sp.make_plan(SAKE, concave=False).diffuse
    plan = sp.make_plan(SAKE.replace(light_radius_mm=10.0), concave=True, has_diffuse_floor=True)
    assert plan.diffuse and plan.diffuse_bounces == 1
    assert plan.light_radius_m == pytest.approx(0.01)


def test_samples_follow_the_noise_target_from_the_gradient() -> None:
    # A Gaussian highlight of sigma 3 px, peak 1: worst single-sample variance |∇I|²/12.
    y, x = np.mgrid[0:64, 0:64]
    img = np.exp(-((x - 32.0) ** 2 + (y - 32.0) ** 2) / (2 * 3.0 ** 2))
    var = sp.single_sample_variance(img, SAKE)
    g = math.exp(-0.5) / 3.0
    assert float(var.max()) == pytest.approx(g * g / 12, rel=0.1)  # central differences: -7 %
    n1 = sp.make_plan(SAKE, concave=False, variance=var, peak=1.0, noise_target=0.02).samples
    n2 = sp.make_plan(SAKE, concave=False, variance=var, peak=1.0, noise_target=0.01).samples
    assert n2 == pytest.approx(4 * n1, rel=0.05)   # spp ∝ 1/τ²
    # A sphere light adds light-position jitter: more samples for the same target.
    big = sp.single_sample_variance(img, SAKE.replace(light_radius_mm=20.0))
    assert big.max() > 2 * var.max()
    with pytest.raises(UrushiInputError):
        sp.samples_for_noise(var, 1.0, 1.5)


def test_border_from_mask_and_bad_borders() -> None:
    mask = np.zeros((50, 80), bool)
    mask[10:20, 30:35] = True
    assert sp.border_from_mask(mask, 2) == (28, 8, 37, 22)
    with pytest.raises(UrushiInputError, match="outside"):
        sp.make_plan(SAKE, concave=False, border_px=(0, 0, 600, 10))
    with pytest.raises(UrushiInputError, match="mesh or an explicit"):
        sp.make_plan(SAKE)


def test_all_effects_reference_keeps_the_measurement_filter() -> None:
    ref = sp.all_effects_plan(SAKE, 64)
    assert ref.glossy_bounces == ref.max_bounces == 12 and ref.caustics_reflective
    assert ref.pixel_filter == "BOX" and ref.border_px is None


def test_scanner_noise_on_a_flat_plate_is_not_concavity() -> None:
    # The concavity tolerance follows the mesh's detail (fine V-grooves above are concave), but
    # height noise of 0.5 % of the 2 mm edge length, as a scanner leaves, is not a groove.
    from urushi.core.capture.mesh_io import make_mesh

    x, y = np.meshgrid(np.linspace(-0.02, 0.02, 21), np.linspace(-0.02, 0.02, 21), indexing="ij")
    z = np.random.default_rng(0).normal(0.0, 1e-5, x.shape)
    mesh = make_mesh(np.stack([x, y, z], -1).reshape(-1, 3), shapes._grid_faces(21, 21, wrap_cols=False))
    plan = sp.make_plan(SAKE, mesh)
    assert plan.concave_fraction == 0.0 and plan.glossy_bounces == 0


def test_bowl_is_concave_and_its_reasons_say_why() -> None:
    """issue 21: every vertex of a hemispherical bowl is on its convex hull, yet its inside reflects
    onto itself; the plan must find those mirror paths (it called the bowl convex before)."""
    theta = np.linspace(0.0, np.pi / 2, 16)
    bowl = shapes.revolve(0.02 * np.sin(theta), 0.02 * (1 - np.cos(theta)), 48, name="bowl")
    cap = capture.preset("sake-cup")
    found = sp.mirror_paths(bowl, cap.camera_position_m(), cap.light_position_m())
    assert found.hits > 0 and found.fraction > 0
    plan = sp.make_plan(cap, bowl)
    assert plan.glossy_bounces > 0 and plan.concave_fraction > 0
    assert "glossy reflection" in plan.reasons["bounces"]
    # The fit border decides: on the wall the mirror paths hit the bowl again; around the floor,
    # where the direct highlight is, they leave it, and the plan says where they went.
    def around(point):
        x, y = sp.project_to_pixels(np.array([point]), cap)[0]
        return (int(x) - 20, int(y) - 20, int(x) + 20, int(y) + 20)

    wall = sp.mirror_paths(bowl, cap.camera_position_m(), cap.light_position_m(), capture=cap,
                           border_px=around([0.015, 0.0, 0.0068]))
    assert wall.tested_in_border > 0 and wall.hits_in_border > 0
    floor = sp.make_plan(cap, bowl, border_px=around([0.0, 0.0, 0.0]))
    assert floor.glossy_bounces == 0 and "outside the fitted region" in floor.reasons["bounces"]
    sphere = sp.make_plan(cap, shapes.sphere(0.02, 16, 32))
    assert sphere.glossy_bounces == 0 and "convex" in sphere.reasons["bounces"]


def test_projection_matches_the_camera_convention() -> None:
    cap = capture.preset("sake-cup", width=101, height=81)
    centre = sp.project_to_pixels(np.zeros((1, 3)), cap)[0]
    assert centre == pytest.approx([50.0, 40.0], abs=1e-9)     # the origin is at the principal point
