"""Texture maps from a laser scan (issue 19; docs/maps.md): normal, height, R, m and roughness maps.

    from urushi.core import heightmap, maps
    ms = maps.make_maps(heightmap.load("scan.x3p"), window_m=102e-6, tileable="periodic")
    ms.separation["R_meso"], ms.separation["R_micro"]
    maps.files.write(ms, "out/")           # the EXRs and maps.json

Modules: :mod:`.separation` (window W: mesoscale normals vs the spread within W), :mod:`.tiling`
(seamless tiles), :mod:`.encode` (m from R, Cycles' Roughness input, tangent-space normals),
:mod:`.build` (``make_maps``), :mod:`.files` (the EXRs and ``maps.json``).
"""

from .build import MapSet, make_maps

__all__ = ["MapSet", "make_maps"]
