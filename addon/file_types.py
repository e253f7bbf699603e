"""The file types each workflow reads: file-browser filters and drag-and-drop extensions.

Built from the readers' own tables where core has one, so a new height-map format shows up in
the browser and the drop handler without a change here.
"""

from __future__ import annotations

from ..core.heightmap.readers import EXTENSIONS as _HEIGHT_MAP_READERS

#: Height maps ``core.heightmap.load`` reads (by extension).
HEIGHT_MAP: tuple[str, ...] = tuple(_HEIGHT_MAP_READERS)
#: Camera RAW files LibRaw (rawpy) reads that Urushi was tried with or documents.
RAW: tuple[str, ...] = (".dng", ".arw", ".cr2", ".cr3", ".nef", ".nrw", ".orf", ".rw2", ".raf", ".pef", ".srw",
                        ".3fr", ".iiq", ".erf", ".kdc", ".mos")
#: Linear HDR images (the merge's output, a flat sample's or a curved object's photo).
HDR_IMAGE: tuple[str, ...] = (".exr",)
#: Meshes ``core.capture.mesh_io.read_mesh`` reads.
MESH: tuple[str, ...] = (".obj", ".ply")
#: Sample libraries and calibrations.
LIBRARY: tuple[str, ...] = (".json", ".csv")
CALIBRATION: tuple[str, ...] = (".json", ".csv")
#: Spectral CSVs (reflectance, illuminant).
SPECTRUM: tuple[str, ...] = (".csv",)


def glob(exts: tuple[str, ...]) -> str:
    """File-browser filter: ``(".csv", ".x3p")`` → ``"*.csv;*.x3p"``."""
    return ";".join(f"*{e}" for e in exts)


def extensions(exts: tuple[str, ...]) -> str:
    """``FileHandler.bl_file_extensions``: ``(".csv", ".x3p")`` → ``".csv;.x3p"``."""
    return ";".join(exts)
