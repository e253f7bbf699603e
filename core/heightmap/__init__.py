"""Physical roughness R from laser height maps (paper §3): the standard deviation of normals.

    from urushi.core import heightmap
    hm = heightmap.load("scan.x3p")          # or any format of docs/roughness.md (.plu, .sur, .csv, …)
    res = heightmap.roughness(hm, detrend="moving-average:51", normals="pca", k=6)
    res.R, res.Sdq, res.n_valid, res.to_dict()

Modules: :mod:`.readers` (``load``), :mod:`.formats` (the format registry and readers), :mod:`.x3p`
(ISO 25178-72, read safely), :mod:`.detrend`,
:mod:`.normals`, :mod:`.statistics` (R, Sdq, noise), :mod:`.pipeline` (``roughness``),
:mod:`.plots` (paper Figs. 5–7). See docs/roughness.md.
"""

import importlib
from typing import Any

from .model import HeightMap, RoughnessResult, make_heightmap

__all__ = ["HeightMap", "RoughnessResult", "load", "make_heightmap", "roughness"]
#: Loaded on first use (PEP 562): ``roughness`` pulls in scipy, and the command line imports
#: ``heightmap.formats`` for its ``--format`` choices on every start, also for other commands.
_LAZY = {"roughness": ".pipeline", "load": ".readers"}
_SUBMODULES = {"detrend", "formats", "model", "normals", "pipeline", "plots", "readers", "statistics", "x3p"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    if name in _SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
