"""Per-sample geometry of one render (normals, positions, light visibility) for the analytic fit."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse

from ...capture.description import Capture
from ...util.results import ResultMixin
from .quadrature import pixel_weights
from .specular import SpecularModel


def white_reference(capture: Capture) -> float:
    """Radiance of a white Lambertian plate at the origin (normal +Z) under the capture's light
    of 1 W/sr: ``cos θ_l / (π d_l²)`` — what a photo normalized by a white reference divides by."""
    d = capture.light_distance_mm * 1e-3
    return math.cos(math.radians(capture.light_tilt_deg)) / (math.pi * d * d)


@dataclass(frozen=True)
class Geometry(ResultMixin):
    """Per-sample geometry of one render, ``supersample``² point samples per pixel.

    Attributes
    ----------
    normal, position
        (H·s, W·s, 3) unit shading normals and world positions [m] of the first hit.
    visibility
        (H·s, W·s) fraction of the light visible from the point (0 in shadow).
    coverage
        (H·s, W·s) bool, True where the sample hits the object.
    camera, light
        Camera and light positions [m].
    supersample
        Samples per pixel along each axis.
    border_px
        ``(x0, y0, x1, y1)`` pixel rectangle of the image these samples cover.
    """

    normal: np.ndarray = field(metadata={"json": False})
    position: np.ndarray = field(metadata={"json": False})
    visibility: np.ndarray = field(metadata={"json": False})
    coverage: np.ndarray = field(metadata={"json": False})
    camera: np.ndarray = field(metadata={"json": False})
    light: np.ndarray = field(metadata={"json": False})
    supersample: int = 1
    border_px: tuple[int, int, int, int] = (0, 0, 0, 0)

    @property
    def shape_px(self) -> tuple[int, int]:
        """(H, W) pixels covered."""
        s = self.supersample
        return self.coverage.shape[0] // s, self.coverage.shape[1] // s

    def pooling(self) -> sparse.csr_matrix:
        """(H·W, H·s·W·s) sparse map from samples (row-major) to pixel box averages
        (:func:`pixel_weights` along each axis)."""
        h, w = self.shape_px
        return sparse.kron(pixel_weights(h, self.supersample), pixel_weights(w, self.supersample), format="csr")

    def pixel_mean(self, samples: np.ndarray) -> np.ndarray:
        """Box-average ``samples`` (H·s, W·s) over each pixel (H, W): what a camera pixel integrates."""
        h, w = self.shape_px
        s = self.supersample
        wy, wx = pixel_weights(h, s), pixel_weights(w, s)
        return np.asarray((wx @ (wy @ samples[:h * s, :w * s]).T).T)

    def _directions(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        to_l = self.light[None, None, :] - self.position
        to_v = self.camera[None, None, :] - self.position
        r2 = np.sum(to_l * to_l, axis=-1)
        l = to_l / np.sqrt(r2)[..., None]
        v = to_v / np.linalg.norm(to_v, axis=-1, keepdims=True)
        return l, v, r2, np.sum(self.normal * l, axis=-1)

    def specular_model(self, ior: float = 1.5, lobe: str = "beckmann") -> SpecularModel:
        """The specular image as a function of m, with every m-independent term computed once."""
        return SpecularModel.from_geometry(self, ior, lobe)

    def specular(self, m: float, ior: float = 1.5, lobe: str = "beckmann") -> np.ndarray:
        """(H, W) specular radiance ``f_s(m) (n·l) V / r²`` (light of 1 W/sr), box-averaged."""
        return self.specular_model(ior, lobe)(m)

    def lambert(self) -> np.ndarray:
        """(H, W) radiance of a white Lambertian surface, ``(n·l) V / (π r²)``, box-averaged."""
        _, _, r2, nl = self._directions()
        return self.pixel_mean(np.where(self.coverage, np.maximum(nl, 0.0) * self.visibility / (math.pi * r2), 0.0))


def geometry_from_passes(normal: np.ndarray, position: np.ndarray, diffuse_direct: np.ndarray,
                         alpha: np.ndarray, capture: Capture, supersample: int,
                         border_px: tuple[int, int, int, int]) -> Geometry:
    """Geometry from Cycles passes of a white Lambertian render that point-samples sub-pixels.

    The visibility is the Diffuse Direct pass divided by its unshadowed value
    ``(n·l)/(π r²)`` at each sample (a white Lambertian surface under a 1 W/sr light).
    """
    n = np.asarray(normal, dtype=np.float64)
    p = np.asarray(position, dtype=np.float64)
    length = np.linalg.norm(n, axis=-1)
    coverage = (np.asarray(alpha) > 0.5) & (length > 0.5)
    n = np.where(coverage[..., None], n / np.maximum(length, 1e-12)[..., None], 0.0)
    light = capture.light_position_m()
    to_l = light[None, None, :] - p
    r2 = np.sum(to_l * to_l, axis=-1)
    nl = np.sum(n * to_l, axis=-1) / np.sqrt(r2)
    expected = np.maximum(nl, 0.0) / (math.pi * r2)
    dd = np.asarray(diffuse_direct, dtype=np.float64)
    dd = dd.mean(axis=-1) if dd.ndim == 3 else dd
    with np.errstate(divide="ignore", invalid="ignore"):
        vis = np.where(expected > 0, np.clip(dd / expected, 0.0, 1.0), 0.0)
    return Geometry(normal=n, position=p, visibility=vis, coverage=coverage,
                    camera=capture.camera_position_m(), light=light, supersample=int(supersample),
                    border_px=tuple(int(b) for b in border_px))
