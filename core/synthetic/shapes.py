"""Synthetic curved objects with known geometry, for the curved-object fit (paper §6.2).

All shapes are :class:`~urushi.core.capture.mesh_io.Mesh` objects in metres with outward
(counter-clockwise) faces, centred on the origin of the capture geometry (docs/design.md):

- :func:`sphere` and :func:`cylinder` (axis along +Y, so the highlight line runs along the
  image's vertical axis) are convex: a mirror ray leaving them never hits them again.
- :func:`grooved_plate` is a plate in the XY plane with parallel concave grooves along Y,
  like the front of the paper's towel holder (Fig. 18a): light reflects from one groove
  wall onto the other, so glossy interreflection matters.
- :func:`sake_cup` is a shallow bowl of revolution about +Z (Fig. 1e, Fig. 17), whose
  inside is concave.
- :func:`towel_holder` is a curved panel along +Y: a concave grooved front and a convex
  back (Fig. 1d, Fig. 18a/b).

:func:`write` stores any of them as OBJ or PLY in millimetres (the scanner convention).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..util.errors import UrushiInputError
from ..capture.mesh_io import Mesh, make_mesh, write_obj, write_ply


def _grid_faces(n_rows: int, n_cols: int, wrap_cols: bool) -> np.ndarray:
    """Two triangles per quad of a (n_rows x n_cols) vertex grid, counter-clockwise in (col, row)."""
    cols = n_cols if wrap_cols else n_cols - 1
    r, c = np.meshgrid(np.arange(n_rows - 1), np.arange(cols), indexing="ij")
    a = r * n_cols + c
    b = r * n_cols + (c + 1) % n_cols
    d = (r + 1) * n_cols + c
    e = (r + 1) * n_cols + (c + 1) % n_cols
    return np.concatenate([np.stack([a, b, e], -1).reshape(-1, 3), np.stack([a, e, d], -1).reshape(-1, 3)])


def sphere(radius: float = 0.04, n_lat: int = 64, n_lon: int = 128) -> Mesh:
    """UV sphere of ``radius`` [m] about the origin, poles on ±Z.

    ``n_lat`` rings between the poles, ``n_lon`` vertices around each ring.
    """
    theta = np.linspace(0.0, np.pi, n_lat + 1)[1:-1]          # ring polar angles, poles apart
    phi = np.linspace(0.0, 2.0 * np.pi, n_lon, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    ring = radius * np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1).reshape(-1, 3)
    top, bottom = len(ring), len(ring) + 1
    verts = np.vstack([ring, [[0.0, 0.0, radius]], [[0.0, 0.0, -radius]]])
    # Rows run from +Z to -Z, so (col, row) order is clockwise seen from outside: flip.
    body = _grid_faces(n_lat - 1, n_lon, wrap_cols=True)[:, ::-1]
    j = np.arange(n_lon)
    cap_top = np.stack([np.full(n_lon, top), j, (j + 1) % n_lon], -1)
    last = (n_lat - 2) * n_lon
    cap_bottom = np.stack([np.full(n_lon, bottom), last + (j + 1) % n_lon, last + j], -1)
    return make_mesh(verts, np.vstack([body, cap_top, cap_bottom]), name="sphere")


def cylinder(radius: float = 0.03, length: float = 0.1, n_around: int = 128, n_along: int = 8) -> Mesh:
    """Open cylinder (no caps) of ``radius`` and ``length`` [m], axis along +Y through the origin."""
    phi = np.linspace(0.0, 2.0 * np.pi, n_around, endpoint=False)
    y = np.linspace(-length / 2, length / 2, n_along + 1)
    yy, pp = np.meshgrid(y, phi, indexing="ij")
    verts = np.stack([radius * np.sin(pp), yy, radius * np.cos(pp)], -1).reshape(-1, 3)
    return make_mesh(verts, _grid_faces(n_along + 1, n_around, wrap_cols=True), name="cylinder")


def grooved_plate(width: float = 0.06, length: float = 0.06, groove_radius: float = 0.004,
                  n_grooves: int = 5, depth_fraction: float = 0.8, samples_per_groove: int = 48,
                  n_along: int = 4) -> Mesh:
    """Plate in the XY plane (mean normal +Z) with ``n_grooves`` concave circular grooves along Y.

    Each groove is an arc of a circle of ``groove_radius`` [m] sunk ``depth_fraction`` of the
    radius below the top surface; grooves fill ``width`` side by side.
    """
    if not 0.0 < depth_fraction <= 1.0:
        raise UrushiInputError(f"depth_fraction {depth_fraction} must lie in (0, 1]")
    rho = groove_radius
    half = rho * np.sqrt(1.0 - (1.0 - depth_fraction) ** 2)   # half width of one groove's opening
    pitch = 2.0 * half
    n_total = n_grooves * samples_per_groove + 1
    x = np.linspace(-n_grooves * half, n_grooves * half, n_total)
    local = (x + n_grooves * half) % pitch - half
    # Circle centred (1 - depth) * rho above the groove bottom; z = 0 is the top surface.
    z = (1.0 - depth_fraction) * rho - np.sqrt(np.maximum(rho ** 2 - local ** 2, 0.0))
    z -= z.max()
    x = x * (width / (2.0 * n_grooves * half))
    y = np.linspace(-length / 2, length / 2, n_along + 1)
    yy, xx = np.meshgrid(y, x, indexing="ij")
    zz = np.broadcast_to(z, xx.shape)
    verts = np.stack([xx, yy, zz - zz.mean()], -1).reshape(-1, 3)
    return make_mesh(verts, _grid_faces(n_along + 1, n_total, wrap_cols=False), name="grooved")


def v_grooved_plate(width: float = 0.14, length: float = 0.14, pitch: float = 0.5e-3,
                    land_fraction: float = 0.3, opening_deg: float = 90.0) -> Mesh:
    """Plate in the XY plane (mean normal +Z) with straight V-grooves along X, ``pitch`` [m] apart.

    Each period across Y is a flat land of ``land_fraction`` of the pitch and a V of opening
    ``opening_deg``. A 90° V is a two-bounce retroreflector across its axis: a ray reflected
    by both walls leaves with its Y and Z components reversed, so under a light near the
    camera the grooves send a second-bounce highlight where the lands send the direct one.
    """
    if not 0.0 <= land_fraction < 1.0:
        raise UrushiInputError(f"land_fraction {land_fraction} must lie in [0, 1)")
    if not 0.0 < opening_deg < 180.0:
        raise UrushiInputError(f"opening_deg {opening_deg} must lie in (0, 180)")
    n = max(1, int(round(length / pitch)))
    groove = (1.0 - land_fraction) * pitch
    depth = 0.5 * groove / np.tan(np.radians(0.5 * opening_deg))
    # One period: land start, land end (= groove start), groove bottom, next land start.
    y0 = -0.5 * n * pitch + pitch * np.arange(n)[:, None]
    ys = y0 + np.array([0.0, land_fraction * pitch, land_fraction * pitch + 0.5 * groove, pitch])
    zs = np.array([0.0, 0.0, -depth, 0.0])
    # Every facet (land, falling wall, rising wall) gets its own vertices, so that smooth
    # shading keeps the creases sharp; a middle row along X keeps the groove bottoms off the
    # hull's end faces.
    x = np.array([-0.5 * width, 0.0, 0.5 * width])
    strips = [(ys[:, k], ys[:, k + 1], zs[k], zs[k + 1]) for k in range(3) if ys[0, k + 1] > ys[0, k]]
    cell = _grid_faces(3, 2, wrap_cols=False)[:, ::-1]   # rows along X, columns along Y: flip to +Z
    verts, faces = [], []
    for ya, yb, za, zb in strips:
        for j in range(n):
            k = sum(len(v) for v in verts)
            verts.append(np.array([[xi, yy, zz] for xi in x for yy, zz in ((ya[j], za), (yb[j], zb))]))
            faces.append(cell + k)
    top = np.vstack(verts)
    faces = np.vstack(faces)
    # A base 2 mm below (facing -Z) makes it a slab: the grooves then lie inside its convex hull.
    k = len(top)
    base = np.array([[-0.5 * width, ys[0, 0], -2e-3], [0.5 * width, ys[0, 0], -2e-3],
                     [0.5 * width, ys[-1, -1], -2e-3], [-0.5 * width, ys[-1, -1], -2e-3]])
    faces = np.concatenate([faces, k + np.array([[0, 2, 1], [0, 3, 2]])])
    return make_mesh(np.vstack([top, base]), faces, name="v-grooved")


def revolve(r: np.ndarray, z: np.ndarray, n_around: int = 128, name: str = "revolved") -> Mesh:
    """Surface of revolution about +Z of the profile (r[i], z[i]) [m], r ≥ 0.

    Faces are outward when the outside of the profile lies on the left of its direction of
    travel in the (r, z) half-plane; profile points with r = 0 become a single pole vertex.
    """
    r = np.asarray(r, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    if r.shape != z.shape or r.ndim != 1 or r.size < 2 or np.any(r < 0):
        raise UrushiInputError("revolve: r and z must be equal-length 1-D profiles with r >= 0")
    phi = np.linspace(0.0, 2.0 * np.pi, n_around, endpoint=False)
    verts: list[np.ndarray] = []
    index: list[np.ndarray] = []
    count = 0
    for ri, zi in zip(r, z):
        if ri == 0.0:
            verts.append(np.array([[0.0, 0.0, zi]]))
            index.append(np.full(n_around, count))
            count += 1
        else:
            verts.append(np.stack([ri * np.cos(phi), ri * np.sin(phi), np.full(n_around, zi)], -1))
            index.append(count + np.arange(n_around))
            count += n_around
    faces = []
    j = np.arange(n_around)
    for k in range(len(r) - 1):
        a, b = index[k], index[k + 1]
        a1, b1 = a[(j + 1) % n_around], b[(j + 1) % n_around]
        quad1 = np.stack([a, b, b1], -1)
        quad2 = np.stack([a, b1, a1], -1)
        for tri in (quad1, quad2):
            keep = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])
            faces.append(tri[keep])
    return make_mesh(np.vstack(verts), np.vstack(faces), name=name)


def sake_cup(rim_radius: float = 0.04, height: float = 0.02, foot_radius: float = 0.015,
             wall: float = 0.002, n_profile: int = 48, n_around: int = 128) -> Mesh:
    """A shallow lacquer sake cup (sakazuki) as a body of revolution about +Z [m].

    The profile runs from the centre of the foot's underside, out and up the outer wall,
    over the rounded rim and down the concave inside to the centre of the (flat, locally)
    inner bottom, whose top is at z = 0 (the origin of the capture geometry).
    """
    s = np.linspace(0.0, 1.0, n_profile)
    # Outer wall: a power-law bowl from the foot to the rim; inside: the same, offset by `wall`.
    outer_r = foot_radius + (rim_radius - foot_radius) * s
    outer_z = -wall + (height + wall) * s ** 2
    inner_r = (rim_radius - wall) * s[::-1]
    inner_z = height * s[::-1] ** 2
    foot_r = np.linspace(0.0, foot_radius, 6)[:-1]
    rim_phi = np.linspace(0.0, np.pi, 7)[1:-1]
    rim_r = rim_radius - wall / 2 + (wall / 2) * np.cos(rim_phi)
    rim_z = height + (wall / 2) * np.sin(rim_phi)
    r = np.concatenate([foot_r, outer_r, rim_r, inner_r])
    z = np.concatenate([np.full(foot_r.size, -wall), outer_z, rim_z, inner_z])
    # Walked from the underside's centre outward the outside lies to the right: reverse it.
    return revolve(r[::-1], z[::-1], n_around=n_around, name="sake_cup")


def _groove_depth(s: np.ndarray, centres: np.ndarray, groove_radius: float, depth: float) -> np.ndarray:
    """Depth [m] of circular grooves (radius ``groove_radius``, ``depth`` deep) at arc length ``s``."""
    u = s[:, None] - centres[None, :]
    cut = np.sqrt(np.maximum(groove_radius ** 2 - u ** 2, 0.0)) - (groove_radius - depth)
    return np.clip(cut, 0.0, None).max(axis=1)


def towel_holder(radius: float = 0.06, arc_deg: float = 60.0, length: float = 0.12, thickness: float = 0.006,
                 n_grooves: int = 3, groove_radius: float = 0.006, groove_depth: float = 0.002,
                 groove_pitch: float = 0.014, n_profile: int = 401, n_along: int = 4, side: str = "front") -> Mesh:
    """A lacquer towel holder's curved panel (Fig. 1d, Fig. 18): a cylindrical shell along +Y [m].

    The front is the concave side of a circle of ``radius`` spanning ``arc_deg``, with
    ``n_grooves`` circular grooves (``groove_radius``, ``groove_depth`` deep, ``groove_pitch``
    apart along the arc, one on the centre line when odd) running along the axis: there "gloss
    appears in the grooves on the concave surface" (§6.2), and light reflected by one groove
    wall reaches the other. The back, ``thickness`` further out, is convex and smooth. A closed
    solid with outward faces.

    ``side``: ``"front"`` faces +Z (towards the paper's towel-holder capture, camera 300 mm, light
    1160 mm, both on the axis), the land on the centre line at z = 0 (a centre groove's bottom at
    −depth); ``"back"`` turns the panel over (180° about Y), the convex back's crest at z = 0.

    Examples
    --------
    >>> m = towel_holder(n_profile=101)
    >>> sorted({round(float(z), 4) for z in m.vertices[np.abs(m.vertices[:, 0]) < 1e-12, 2]})  # centre line
    [-0.006, -0.002]
    """
    if side not in ("front", "back"):
        raise UrushiInputError(f"side {side!r}: use 'front' or 'back'")
    if not 0.0 < groove_depth < groove_radius or not 0.0 < arc_deg < 180.0 or thickness <= groove_depth:
        raise UrushiInputError("towel_holder: need 0 < groove_depth < groove_radius, groove_depth < thickness "
                               "and 0 < arc_deg < 180")
    half = np.radians(arc_deg) / 2.0
    phi = np.linspace(-half, half, n_profile)
    centres = groove_pitch * (np.arange(n_grooves) - (n_grooves - 1) / 2.0)
    # The front circle is centred (0, radius) above the centre line; grooves cut away from the centre.
    r_front = radius + _groove_depth(radius * phi, centres, groove_radius, groove_depth)
    front = np.stack([r_front * np.sin(phi), radius - r_front * np.cos(phi)], -1)
    back = np.stack([(radius + thickness) * np.sin(phi), radius - (radius + thickness) * np.cos(phi)], -1)
    loop = np.vstack([front, back[::-1]])          # the cross-section, clockwise in (x, z)
    if side == "back":
        loop = -loop
        loop[:, 1] -= loop[:, 1].max()
    y = np.linspace(-length / 2, length / 2, n_along + 1)
    n = len(loop)
    verts = np.concatenate([np.column_stack([loop[:, 0], np.full(n, yj), loop[:, 1]]) for yj in y])
    body = _grid_faces(n_along + 1, n, wrap_cols=True)
    # End caps: quads between front point i and the back point of the same angle (index n − 1 − i).
    i = np.arange(n_profile - 1)
    quads = np.stack([i, i + 1, n - 2 - i, n - 1 - i], -1)
    end = n * n_along
    caps = np.vstack([quads[:, [0, 2, 1]], quads[:, [0, 3, 2]],
                      end + quads[:, [0, 1, 2]], end + quads[:, [0, 2, 3]]])
    return make_mesh(verts, np.vstack([body, caps]), name="towel_holder")


def write(mesh: Mesh, path: str | os.PathLike, units: str = "mm") -> Path:
    """Write a mesh as OBJ or PLY (binary) by the file's extension, in ``units`` (default mm)."""
    path = Path(path)
    if path.suffix.lower() == ".obj":
        return write_obj(mesh, path, units)
    if path.suffix.lower() == ".ply":
        return write_ply(mesh, path, units)
    raise UrushiInputError(f"{path}: use a .obj or .ply file name")


def exact_geometry(capture, shape: str = "sphere", radius: float = 0.02, supersample: int = 4,
                   border_px: tuple[int, int, int, int] | None = None):
    """The analytic method's geometry of an exact sphere or cylinder (axis +Y) at the origin.

    Camera rays through ``supersample``² sub-pixel centres of every pixel in ``border_px``
    (whole frame if None) are intersected with the exact surface in float64, so the result
    is what a perfect geometry render would give; visibility is 1 where ``n·l > 0`` (a
    convex object shadows only itself from behind).

    Returns
    -------
    urushi.core.fit.curved.Geometry
    """
    from ..capture import geometry as geo
    from ..fit.curved import Geometry

    if shape not in ("sphere", "cylinder"):
        raise UrushiInputError(f"shape {shape!r}: use 'sphere' or 'cylinder'")
    x0, y0, x1, y1 = border_px or (0, 0, capture.width, capture.height)
    s = int(supersample)
    sub = (np.arange(s) + 0.5) / s - 0.5
    xs = (np.arange(x0, x1)[:, None] + sub[None, :]).ravel()
    ys = (np.arange(y0, y1)[:, None] + sub[None, :]).ravel()
    yy, xx = np.meshgrid(ys, xs, indexing="ij")
    cam = capture.camera_position_m()
    rays = geo.rays_to_world(geo.pixel_rays(capture.width, capture.height, capture.focal_px(), xx, yy),
                             geo.camera_basis(cam))
    rays = rays / np.linalg.norm(rays, axis=-1, keepdims=True)
    # Solve |P(t)|² = ρ² (sphere) or |P(t)_xz|² = ρ² (cylinder) for the first positive t.
    keep = np.array([1.0, 1.0, 1.0]) if shape == "sphere" else np.array([1.0, 0.0, 1.0])
    o, d = cam * keep, rays * keep
    a = np.sum(d * d, axis=-1)
    b = 2.0 * np.sum(o * d, axis=-1)
    c = float(o @ o) - radius * radius
    disc = b * b - 4.0 * a * c
    hit = disc > 0
    with np.errstate(invalid="ignore"):
        # q-form of the quadratic avoids cancellation for the near root.
        q = -0.5 * (b - np.sqrt(np.where(hit, disc, 0.0)))
        t = np.where(hit, c / q, np.nan)
    pos = cam + t[..., None] * rays
    normal = np.where(hit[..., None], pos * keep, 0.0)
    normal = normal / np.maximum(np.linalg.norm(normal, axis=-1, keepdims=True), 1e-300)
    light = capture.light_position_m()
    nl = np.sum(normal * (light - np.where(hit[..., None], pos, 0.0)), axis=-1)
    vis = np.where(hit & (nl > 0), 1.0, 0.0)
    return Geometry(normal=normal, position=np.where(hit[..., None], pos, 0.0), visibility=vis, coverage=hit,
                    camera=cam, light=light, supersample=s, border_px=(x0, y0, x1, y1))
