"""roughness() normals equal the issue-17 floors (benchmarks/floors_heightmap.py) to 1e-12 rad."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from urushi.core import heightmap
from urushi.core.synthetic import surfaces as S

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import floors_heightmap as F  # noqa: E402  (the benchmark's floor: plain numpy, no masks)


@pytest.mark.parametrize("normals,floor", [("pca", F.pca_floor), ("gradient", F.gradient_floor)])
def test_normals_equal_the_floor(normals, floor):
    surf = S.random_surface((150, 131), target_R=S.PAPER_R["lacquer C"], correlation_length=20e-6, seed=5)
    z = surf.z + 3e-6 * np.linspace(0.0, 1.0, 131)  # a tilt for the plane detrend to remove
    res = heightmap.roughness(z, (2e-6, 2e-6), normals=normals)
    inner, ref = res.normals[1:-1, 1:-1], floor(res.deviation, (2e-6, 2e-6))
    angle = np.arctan2(np.linalg.norm(np.cross(inner, ref), axis=-1), np.einsum("...i,...i->...", inner, ref))
    assert angle.shape == (148, 129) and float(angle.max()) < 1e-12  # the floor's stencil needs a square pitch
    assert res.Sdq == pytest.approx(float(np.sqrt(np.mean(
        (np.gradient(res.deviation, 2e-6, 2e-6)[1][1:-1, 1:-1]) ** 2
        + (np.gradient(res.deviation, 2e-6, 2e-6)[0][1:-1, 1:-1]) ** 2))), rel=2e-2)
