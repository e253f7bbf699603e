"""The specular image of a :class:`~.geometry.Geometry` as a fast function of m (eq. 14)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy import sparse

from ...optics import microfacet as mf

if TYPE_CHECKING:
    from .geometry import Geometry

@dataclass(frozen=True)
class SpecularModel:
    """``m ↦`` box-averaged specular image of a :class:`Geometry`, for a fast 1-D search.

    Eq. 14 per sample is ``f_s (n·l) V / r² = F D G V / (4 (n·v) r²)``. Only the NDF ``D``
    and the Smith term ``G`` depend on m, so the tan²θ of the half-vector, light and view
    directions (from components), the Fresnel factor, ``V / (4 (n·v) r²)`` and the m-free
    part of ``log D`` (:attr:`urushi.core.optics.microfacet.Lobe.m_free`: for Beckmann
    ``2 ln(1 + tan²θ_h) − ln π``) are computed once, on the samples that can contribute
    (object hit, lit, facing the camera). Each evaluation is then the m-dependent part of
    ``log D`` (Beckmann: ``−tan²θ_h/m² − 2 ln m``) and one exponential per sample, the
    Smith term only where it is not 1 to double precision
    (:attr:`~urushi.core.optics.microfacet.Lobe.lambda_negligible`), and a sparse product
    that box-averages the samples to pixels (:func:`~.quadrature.pixel_weights`).

    The lobe is any microfacet lobe of :data:`urushi.core.optics.microfacet.LOBES`
    (``beckmann``, the paper's, by default; ``ggx``).

    Attributes
    ----------
    shape_px
        (H, W) of the image it returns.
    pixels
        Flat indices (into H·W) of the pixels it computes; the others are returned as 0
        (see :meth:`restrict`).
    lobe
        Registry name of the microfacet lobe.

    Examples
    --------
    >>> model = geometry.specular_model(lobe="ggx")          # doctest: +SKIP
    >>> image = model(0.02)                                   # doctest: +SKIP
    """

    shape_px: tuple[int, int]
    pixels: np.ndarray
    pooling: sparse.csr_matrix          # (len(pixels), n) samples → pixels
    log_amplitude: np.ndarray           # (n,) ln(F V / (4 (n·v) r²)) + m-free part of ln D
    tan2_h: np.ndarray
    tan2_lv_max: np.ndarray             # (n,) max(tan²θ_l, tan²θ_v): where Smith Λ matters
    tan2_l: np.ndarray
    tan2_v: np.ndarray
    lobe: str = "beckmann"

    @classmethod
    def from_geometry(cls, geometry: Geometry, ior: float = 1.5, lobe: str = "beckmann") -> "SpecularModel":
        """The model of ``geometry``'s samples for the microfacet ``lobe`` and Fresnel index ``ior``."""
        lb = mf.get_lobe(lobe, microfacet=True)
        g = geometry
        l, v, r2, nl = g._directions()
        n = g.normal
        nv = np.sum(n * v, axis=-1)
        h = l + v
        lh = np.sum(l * h, axis=-1) / np.sqrt(np.sum(h * h, axis=-1))
        t_h = mf.tan2_about(h, n)
        fres = mf.fresnel_dielectric(lh, ior)
        with np.errstate(divide="ignore", invalid="ignore"):
            amp = fres * g.visibility / (4.0 * nv * r2)
        hh, ww = g.shape_px
        s = g.supersample
        live = g.coverage & (nl > 0.0) & (nv > 0.0) & (amp > 0.0) & np.isfinite(amp) & np.isfinite(t_h)
        idx = np.flatnonzero(live[:hh * s, :ww * s])

        def crop(a: np.ndarray) -> np.ndarray:
            """The contributing samples of a (H·s, W·s) array, flat, in pooling order."""
            return a[:hh * s, :ww * s].ravel()[idx]

        t_h, t_l, t_v = crop(t_h), crop(mf.tan2_about(l, n)), crop(mf.tan2_about(v, n))
        log_amp = np.log(crop(amp)) + lb.m_free(t_h) - math.log(math.pi)
        return cls(shape_px=(hh, ww), pixels=np.arange(hh * ww), pooling=g.pooling()[:, idx].tocsr(),
                   log_amplitude=log_amp, tan2_h=t_h, tan2_lv_max=np.maximum(t_l, t_v), tan2_l=t_l, tan2_v=t_v,
                   lobe=lobe)

    def restrict(self, pixels: np.ndarray) -> "SpecularModel":
        """The same model computing only ``pixels`` ((H, W) bool) and the samples they use."""
        keep = np.flatnonzero(np.asarray(pixels, bool).ravel()[self.pixels])
        pool = self.pooling[keep]
        cols = np.unique(pool.indices)
        return SpecularModel(shape_px=self.shape_px, pixels=self.pixels[keep], pooling=pool[:, cols].tocsr(),
                             log_amplitude=self.log_amplitude[cols], tan2_h=self.tan2_h[cols],
                             tan2_lv_max=self.tan2_lv_max[cols], tan2_l=self.tan2_l[cols], tan2_v=self.tan2_v[cols],
                             lobe=self.lobe)

    def samples(self, m: float) -> np.ndarray:
        """Per-sample ``f_s (n·l) V / r²`` at roughness m of the lobe."""
        m = float(m)
        lb = mf.LOBES[self.lobe]
        with np.errstate(over="ignore", under="ignore"):
            vals = np.exp(self.log_amplitude + lb.log_ndf_m_part(self.tan2_h, m))
        shadowed = np.flatnonzero(self.tan2_lv_max * (m * m) > lb.lambda_negligible)
        if shadowed.size:
            vals[shadowed] *= mf.smith_g2_height_correlated(lb.smith_lambda(self.tan2_l[shadowed], m),
                                                            lb.smith_lambda(self.tan2_v[shadowed], m))
        return vals

    def sample_variance(self, m: float) -> np.ndarray:
        """(H, W) variance of one sample placed uniformly in each pixel: what a 1-spp box-filtered Cycles
        render of this (direct) image scatters by, E[x²] − E[x]² over the pixel's sub-samples.

        Unlike the gradient estimate of the simulation plan it sees texture below a pixel (grooves,
        facets): on the 0.5 mm V-grooves at 2.4 mm pixels the plan asked 13 spp and the renders'
        noise biased m by −8.8 % (docs/capture.md).
        """
        x = self.samples(m)
        out = np.zeros(self.shape_px[0] * self.shape_px[1])
        out[self.pixels] = np.maximum(self.pooling @ (x * x) - (self.pooling @ x) ** 2, 0.0)
        return out.reshape(self.shape_px)

    def __call__(self, m: float) -> np.ndarray:
        """(H, W) box-averaged specular image at roughness m (0 outside :attr:`pixels`)."""
        out = np.zeros(self.shape_px[0] * self.shape_px[1])
        out[self.pixels] = self.pooling @ self.samples(m)
        return out.reshape(self.shape_px)
