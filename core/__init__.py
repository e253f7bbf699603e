"""Numerics and file formats of Urushi. Never imports bpy (tests/core/test_layering.py).

The folders tell the story (docs/ARCHITECTURE.md): ``heightmap`` (scan → R), ``hdr``
(RAW bracket → HDR), ``fit`` (HDR → m, flat and curved), ``calibration`` (R ↔ m, the sample
library), ``optics`` (microfacet models, GGX match, spectra), ``capture`` (capture
description, geometry, simulation plan, meshes), ``export`` (MaterialX, asset catalogs),
``maps`` (texture maps from a scan), ``synthetic`` (test data with known truth), ``demo`` and
``campaign`` (the stages put together), and ``util`` (errors, limits, atomic output, progress, ...).

Modules are imported on demand (``from urushi.core import heightmap``) so that importing
``urushi.core`` stays cheap inside Blender.
"""

import importlib

# Stable names of docs/design.md ("Public Python API") that now live in a subfolder:
# ``from urushi.core import regression`` keeps working.
_PUBLIC_ALIASES = {"regression": ".calibration.regression", "library": ".calibration.library",
                   "microfacet": ".optics.microfacet", "spectra": ".optics.spectra"}


def __getattr__(name: str):
    if name in _PUBLIC_ALIASES:
        return importlib.import_module(_PUBLIC_ALIASES[name], __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
