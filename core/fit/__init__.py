"""Roughness fitting: the flat-sample Beckmann fit of the paper's §4.2 (:func:`fit_flat`).

``from urushi.core import fit; fit.fit_flat(image, deg_per_px, **opts) -> FlatFit``
(docs/design.md). The forward model of the capture is :mod:`.model`, the plots :mod:`.plots`.
"""

from .flat import AMPLITUDE_MODES, CHANNELS, METHODS, fit_flat, load_intensity
from .flat_result import FlatFit
from .model import MODELS, FlatGeometry

__all__ = ["AMPLITUDE_MODES", "CHANNELS", "METHODS", "MODELS", "FlatGeometry", "FlatFit", "fit_flat", "load_intensity"]
