"""Normal-estimator registry, the PCA fast path against eigh, and the PCA tie range (issues 14, 17)."""

from __future__ import annotations

import doctest

import numpy as np
import pytest

from urushi.core import heightmap
from urushi.core.heightmap import normals as N
from urushi.core.heightmap import pca as P
from urushi.core.heightmap import pipeline, statistics as St, ties as T
from urushi.core.synthetic import surfaces as S


def _angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.einsum("...i,...i->...", a, b))


@pytest.mark.parametrize("module", [N, P, St, T, pipeline])
def test_docstring_examples_hold(module) -> None:
    result = doctest.testmod(module)
    assert result.attempted > 0 and result.failed == 0


def test_registry_names_every_estimator_and_its_stencil() -> None:
    assert tuple(N.NORMAL_METHODS) == N.ESTIMATORS == ("pca", "gradient", "plane3x3")
    assert N.stencil("gradient", (1.0, 1.0), 6).shape == (5, 2) and N.stencil("plane3x3", (1.0, 1.0), 6).shape == (9, 2)
    assert [m.uses_k for m in N.NORMAL_METHODS.values()] == [True, False, False]


@pytest.mark.parametrize("make", [
    lambda: S.random_surface((160, 170), target_R=0.06, correlation_length=20e-6, seed=3),
    lambda: S.with_laser(S.random_surface((150, 150), target_R=0.3, correlation_length=10e-6, seed=4),
                         noise_sigma=20e-9, dropout_fraction=0.03),
    lambda: S.tilted_plane((60, 70), tilt_deg=80.0, azimuth_deg=33.0, offset=1e-3),
    lambda: S.sinusoids((120, 100), pitch=(2e-6, 3e-6)),
], ids=["random", "rough-noisy-dropouts", "tilt-80", "anisotropic-pitch"])
def test_closed_form_pca_equals_eigh_to_1e12_rad(make) -> None:
    surf = make()
    mask = surf.mask & np.isfinite(surf.z)
    z = np.where(mask, surf.z - np.nanmean(surf.z), 0.0)
    fast, ok_fast = P.pca_normals(z, mask, surf.pitch, 6)
    slow, ok_slow = P.local_fits(z, mask, surf.pitch, P.neighbour_offsets(surf.pitch, 24), 6, P.solve_tls)
    assert np.array_equal(ok_fast, ok_slow) and ok_fast.sum() > 0.9 * mask.sum()
    assert _angles(fast[ok_fast], slow[ok_fast]).max() < 1e-12


def test_closed_form_plane3x3_equals_the_general_least_squares_path() -> None:
    surf = S.with_laser(S.random_surface((120, 130), target_R=0.2, correlation_length=10e-6, seed=5),
                        noise_sigma=20e-9, dropout_fraction=0.03)
    mask = surf.mask & np.isfinite(surf.z)
    z = np.where(mask, surf.z, 0.0)
    for pitch in (surf.pitch, (2e-6, 3e-6)):
        fast, ok_fast = N.plane3x3_normals(z, mask, pitch)
        slow, ok_slow = P.local_fits(z, mask, pitch, N.stencil("plane3x3", pitch, 9), None, N._solve_lsq)
        assert np.array_equal(ok_fast, ok_slow) and _angles(fast[ok_fast], slow[ok_fast]).max() < 1e-12


def test_tie_choices_split_only_the_shell_of_the_kth_neighbour() -> None:
    assert [c for c, _ in P.tie_choices((1.0, 1.0), 6)] == ["(+1,+1)", "(-1,+1)", "(-1,-1)", "(+1,-1)"]
    assert len(P.tie_choices((1.0, 1.0), 5)) == 1 and len(P.tie_choices((1.0, 1.0), 9)) == 1
    assert [c for c, _ in P.tie_choices((1.0, 1.5), 4)] == ["(+0,+1)", "(+0,-1)"]  # dy > dx: ±y tie
    for label, order in P.tie_choices((1.0, 1.0), 7):  # 2 of 4 diagonals: 6 choices, all valid stencils
        assert len({tuple(o) for o in order}) == len(order) and P.stencil_is_planar(order[:7], (1.0, 1.0))
    assert len(P.tie_choices((1.0, 1.0), 7)) == 6


def test_tie_range_is_exact_on_small_maps_and_names_the_choice() -> None:
    surf = S.sinusoids((90, 90), components=((0.2e-6, 40e-6, 20.0, 0.0), (0.1e-6, 60e-6, 110.0, 1.0)))
    res = heightmap.roughness(surf.z, surf.pitch, detrend="none", keep_arrays=False)
    tie = res.settings["tie"]
    assert res.R_tie_choice == "(+1,+1)" and tie["rows_step"] == 1 and res.R_tie_range == tie["range"]
    mask = np.ones(surf.z.shape, bool)
    z = surf.z - surf.z.mean()
    for label, order in P.tie_choices(surf.pitch, 6):
        n, ok = P.pca_normals(z, mask, surf.pitch, 6, candidates=order)
        assert tie["choices"][label] == pytest.approx(St.spread(n, ok).R, rel=1e-12)
    assert res.R_tie_range[0] <= res.R <= res.R_tie_range[1] and res.R_tie_range[1] > res.R_tie_range[0]
    for other in (dict(normals="gradient"), dict(k=9)):
        assert heightmap.roughness(surf.z, surf.pitch, detrend="none", keep_arrays=False, **other).R_tie_range is None


def test_tie_range_on_a_row_subsample_is_within_its_stated_error() -> None:
    surf = S.random_surface((601, 601), target_R=0.06, correlation_length=15e-6, seed=11)
    mask = np.ones(surf.z.shape, bool)
    z = surf.z - surf.z.mean()
    n, ok = P.pca_normals(z, mask, surf.pitch, 6)
    R = St.spread(n, ok).R
    exact = T.tie_range(z, mask, surf.pitch, 6, n, ok, mask, R, sample_points=10 ** 9)
    sub = T.tie_range(z, mask, surf.pitch, 6, n, ok, mask, R, sample_points=50_000)
    assert exact["rows_step"] == 1 and sub["rows_step"] == 8
    errors = [abs(sub["choices"][c] - exact["choices"][c]) / R for c in exact["choices"]]
    assert errors[0] == 0.0 and max(errors) < 5e-4  # the bound docs/roughness.md states (45k points sampled)


def test_cli_normals_choices_are_the_registry() -> None:
    import argparse

    from urushi.cli import roughness as cli_roughness

    parser = argparse.ArgumentParser()
    cli_roughness.add_arguments(parser)
    action = next(a for a in parser._actions if "--normals" in a.option_strings)
    assert tuple(action.choices) == tuple(N.NORMAL_METHODS)  # hard-coded there: the CLI must not import scipy
