"""The demo's textured material (issue 19, docs/maps.md): an orange-peel lacquer scan → ``urushi maps``.

A synthetic scan (:func:`~..synthetic.textured.two_scale`, labelled synthetic): a fine texture of
R 0.06 (ℓ 12 µm), which the maps put into the m map through the paper's eq. 13, on a gentle
orange peel of R 0.006 (ℓ 150 µm), which goes into the normal map. Written as x3p, read back with
``heightmap.load`` and turned into maps with the defaults of ``urushi maps`` (W = 102 µm, periodic tile).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .. import heightmap
from ..heightmap import x3p
from ..maps import MapSet, files, make_maps
from ..synthetic.textured import two_scale

#: The orange-peel sample: (fine R, fine ℓ, coarse R, coarse ℓ), metres for lengths.
ORANGE_PEEL = {"R_micro": 0.06, "micro_length": 12e-6, "R_meso": 0.006, "meso_length": 150e-6}


def orange_peel_maps(points: int, pitch_m: float, data_dir: Path, maps_dir: Path) -> tuple[Path, MapSet]:
    """Write the scan (``data_dir/orange_peel.x3p``) and its maps (``maps_dir``); returns the scan and the maps."""
    surface = two_scale((points, points), (pitch_m, pitch_m), seed=7, **ORANGE_PEEL)
    data_dir.mkdir(parents=True, exist_ok=True)
    maps_dir.mkdir(parents=True, exist_ok=True)
    scan = data_dir / "orange_peel.x3p"
    x3p.write(scan, surface.z, surface.pitch)
    maps = make_maps(heightmap.load(scan), tileable="periodic")
    files.write(maps, maps_dir, {"scan": str(scan), "synthetic": True, "truth": ORANGE_PEEL})
    return scan, maps


def summary_rows(maps: MapSet) -> list[dict[str, Any]]:
    """The report's table of the textured sample: the spread split and the maps' m."""
    sep, m = maps.separation, maps.statistics["m"]
    return [{"R_total": sep["R_total"], "R_meso (normal map)": sep["R_meso"], "R_micro (R map)": sep["R_micro"],
             "R² defect": sep["conservation_defect"], "m min": m["min"], "m mean": m["mean"], "m max": m["max"],
             "tile (mm)": f"{maps.size_m[0] * 1e3:.3g} × {maps.size_m[1] * 1e3:.3g}"}]
