"""core.capture.raycast: the NumPy BVH gives the brute-force reference's hits on shapes, and is not quadratic."""

from __future__ import annotations

import numpy as np
import pytest

from urushi.core.capture import raycast
from urushi.core.capture.mesh import make_mesh
from urushi.core.synthetic import shapes


def test_a_known_triangle() -> None:
    tri = make_mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    for method in raycast.RAYCAST_METHODS:
        hits = raycast.make_caster(tri, method).cast([[0.2, 0.2, 1.0], [2.0, 2.0, 1.0], [0.2, 0.2, 1.0]],
                                                     [[0, 0, -2.0], [0, 0, -1.0], [0, 0, 1.0]])
        assert hits.hit.tolist() == [True, False, False], method
        assert hits.t[0] == pytest.approx(0.5) and hits.face.tolist() == [0, -1, -1]
    with pytest.raises(ValueError, match="unknown ray-query method"):
        raycast.make_caster(tri, "octree")


def _random_rays(mesh, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rays from face centres (skipping their own face) in random directions, as the plan casts them."""
    rng = np.random.default_rng(seed)
    faces = rng.choice(mesh.n_faces, n)
    origins = mesh.triangles()[faces].mean(axis=1)
    dirs = rng.normal(size=(n, 3))
    return origins, dirs, faces


@pytest.mark.parametrize("name, mesh", [
    ("sake cup", shapes.sake_cup()),
    ("grooved plate", shapes.grooved_plate()),
    ("sphere", shapes.sphere(0.04, 24, 48)),
    ("v-grooved plate", shapes.v_grooved_plate(width=0.01, length=0.01)),
])
def test_bvh_gives_the_brute_force_hits(name, mesh) -> None:
    origins, dirs, faces = _random_rays(mesh, 400, seed=len(name))
    scale = float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))
    ref = raycast.BruteForce(mesh).cast(origins, dirs, skip_faces=faces, t_min=1e-9 * scale)
    got = raycast.NumpyBVH(mesh).cast(origins, dirs, skip_faces=faces, t_min=1e-9 * scale)
    assert 0 < ref.hit.sum() < len(ref.hit) or name == "sphere"   # the shapes hit some rays, miss others
    assert np.array_equal(got.hit, ref.hit)
    assert np.allclose(got.t[got.hit], ref.t[ref.hit], rtol=1e-12)
    assert np.array_equal(got.face, ref.face)
    outside = raycast.NumpyBVH(mesh).cast(origins + 10 * scale * np.array([0, 0, 1.0]), np.tile([0, 0, 1.0], (400, 1)))
    assert not outside.hit.any()


def test_bvh_work_grows_like_log_faces_not_faces(monkeypatch) -> None:
    """Leaf triangles tested per ray stay near constant while the face count grows 16×."""
    tested = []
    for n in (16, 64):
        mesh = shapes.sphere(0.04, n, 2 * n)
        origins, dirs, faces = _random_rays(mesh, 200, seed=1)
        bvh = raycast.NumpyBVH(mesh)
        calls = []
        real = raycast.intersect

        def counting(o, *args):
            calls.append(o.shape[0])
            return real(o, *args)

        monkeypatch.setattr(raycast, "intersect", counting)  # counts the pairs; the real test still runs
        bvh.cast(origins, dirs, skip_faces=faces, t_min=1e-12)
        monkeypatch.setattr(raycast, "intersect", real)
        tested.append(sum(calls) / 200)
    assert tested[1] < 3 * tested[0], tested
