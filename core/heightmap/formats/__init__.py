"""The one registry of height-map formats: extension → reader, file filter, unit rule.

Everything that lists formats is generated from :data:`FORMATS`: the ``--format`` choices
and help of ``urushi roughness``, the Blender file browser filter (:data:`FILTER_GLOB`), the
format table in docs/roughness.md (:func:`docs_table`, checked by
tests/core/test_heightmap_formats.py) and :func:`.readers.load`'s dispatch.

Unit rules
    ``file``
        Heights and pitch come from the file; passing a height unit or pitch is an error.
    ``given``
        The file holds bare numbers: the height unit and the pitch are required.
    ``xyz``
        The height unit and the x/y unit are required; the pitch comes from the coordinates.

Examples
--------
>>> FORMATS["plu"].units, for_path(Path("scan.PLU")).name
('file', 'plu')
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Callable, Optional

from ...util.errors import UrushiInputError
from .. import x3p
from ..model import HeightMap
from . import arrays, datx, digitalsurf, gwyddion, keyence, text, vendor, zygo
from .request import Request

__all__ = ["EXTENSIONS", "FILTER_GLOB", "FORMATS", "Format", "Request", "UNITS_FROM_FILE", "UNITS_GIVEN",
           "UNITS_XYZ", "docs_table", "extension_list", "for_path", "names"]

UNITS_FROM_FILE, UNITS_GIVEN, UNITS_XYZ = "file", "given", "xyz"


@dataclasses.dataclass(frozen=True)
class Format:
    """One height-map format.

    Attributes
    ----------
    name
        The ``--format`` value.
    title
        Instrument or standard, for help and docs.
    extensions
        Lower-case suffixes with the dot, the first one canonical.
    units
        :data:`UNITS_FROM_FILE`, :data:`UNITS_GIVEN` or :data:`UNITS_XYZ`.
    reader
        Who decodes it (for the docs table).
    checked
        What the tests check on it (for the docs table), naming the test file.
    read
        ``read(path, request) -> HeightMap``.
    """

    name: str
    title: str
    extensions: tuple[str, ...]
    units: str
    reader: str
    checked: str
    read: Callable[[Path, Request], HeightMap] = dataclasses.field(repr=False)


def _file_units(read: Callable[[Path], HeightMap]) -> Callable[[Path, Request], HeightMap]:
    return lambda path, req: read(path)


_REAL = "tests/realdata/test_vendor_formats.py"
FORMATS: dict[str, Format] = {f.name: f for f in (
    Format("grid", "text grid (rows of heights)", (".csv", ".txt", ".asc"), UNITS_GIVEN, "Urushi",
           "round trip, header rule, delimiters, markers, hostile text (tests/core/test_heightmap_io.py)",
           text.read_grid),
    Format("xyz", "XYZ point list on a grid", (".xyz",), UNITS_XYZ, "Urushi",
           "any point order, missing nodes, irregular grid refused (tests/core/test_heightmap_io.py)", text.read_xyz),
    Format("npy", "NumPy array", (".npy",), UNITS_GIVEN, "Urushi (header checked before reading)",
           "round trip, corrupt and lying headers (tests/core/test_heightmap_io.py)", arrays.read_npy),
    Format("image", "float TIFF/EXR image", (".tif", ".tiff", ".exr"), UNITS_GIVEN, "OpenImageIO",
           "float EXR/TIFF round trip, integer refused, truncated/corrupt (tests/core/test_heightmap_io.py)",
           arrays.read_image),
    Format("x3p", "ISO 25178-72 XML 3D surface profile", (".x3p",), UNITS_FROM_FILE, "Urushi (hardened ZIP/XML)",
           "types, mask, hostile archives (tests/core/test_heightmap_io.py); real files (tests/realdata/)",
           lambda path, req: x3p.read(path, max_bytes=req.max_bytes)),
    Format("plu", "Sensofar PLU", (".plu",), UNITS_FROM_FILE, "Urushi",
           f"heights and pitch bit-identical to surfalize 0.19.2 on a real file ({_REAL})",
           _file_units(vendor.read_plu)),
    Format("sur", "Digital Surf SUR (classic, compressed)", (".sur",), UNITS_FROM_FILE, "Urushi",
           f"bit-identical to surfalize 0.19.2 on a real file and on its compressed writer output ({_REAL})",
           _file_units(digitalsurf.read_sur)),
    Format("nms", "Nanofocus NMS", (".nms",), UNITS_FROM_FILE, "Urushi",
           f"bit-identical to surfalize 0.19.2 on a real file ({_REAL})", _file_units(vendor.read_nms)),
    Format("opd", "Veeco/Bruker Wyko OPD", (".opd",), UNITS_FROM_FILE, "Urushi",
           f"bit-identical to surfalize 0.19.2 on a real file, anisotropic pitch, invalid points ({_REAL})",
           _file_units(vendor.read_opd)),
    Format("tmd", "TrueMap TMD v2", (".tmd",), UNITS_FROM_FILE, "Urushi",
           f"bit-identical to surfalize 0.19.2 on a real file ({_REAL})", _file_units(vendor.read_tmd)),
    Format("sdf", "ISO 25178-71 SDF (ASCII, binary)", (".sdf",), UNITS_FROM_FILE, "Urushi",
           f"bit-identical to surfalize 0.19.2 on a real ASCII file and its binary writer output ({_REAL})",
           _file_units(digitalsurf.read_sdf)),
    Format("vk4", "Keyence VK4 (VK3)", (".vk4", ".vk3"), UNITS_FROM_FILE, "Urushi",
           "bit-identical to surfalize 0.19.2 on synthesized files (no public real file; "
           "tests/core/test_heightmap_formats.py)", _file_units(keyence.read_vk4)),
    Format("vk6", "Keyence VK6/VK7 (ZIP around a VK4)", (".vk6", ".vk7"), UNITS_FROM_FILE, "Urushi (hardened ZIP)",
           "bit-identical to surfalize 0.19.2 on synthesized files (no public real file; "
           "tests/core/test_heightmap_formats.py)", _file_units(keyence.read_vk6)),
    Format("gwy", "Gwyddion GWY", (".gwy",), UNITS_FROM_FILE, "Urushi",
           "bit-identical to surfalize 0.19.2 on synthesized files, channel choice, mask (no public real file; "
           "tests/core/test_heightmap_formats.py)", _file_units(gwyddion.read_gwy)),
    Format("dat", "Zygo MetroPro DAT", (".dat",), UNITS_FROM_FILE, "Urushi",
           "scale of the MetroPro Reference Guide (= surfalize 0.19.2 / 8 for phase_res 1: surfalize misreads it), "
           f"pitch equal to surfalize, on a real file ({_REAL})", _file_units(zygo.read_dat)),
    Format("datx", "Zygo Mx DATX (HDF5)", (".datx",), UNITS_FROM_FILE, "Urushi (h5py; links to other files refused)",
           "heights and pitch equal to SurfaceTopography 1.25.0 on a file in the Mx layout, mask, refusals "
           "(no public real file; tests/core/test_heightmap_datx.py)", _file_units(datx.read_datx)),
)}

#: Suffix → format name, from :data:`FORMATS`.
EXTENSIONS: dict[str, str] = {ext: f.name for f in FORMATS.values() for ext in f.extensions}
#: The Blender file browser filter, e.g. ``"*.csv;*.txt;…"``.
FILTER_GLOB: str = ";".join(f"*{ext}" for ext in EXTENSIONS)


def names() -> tuple[str, ...]:
    """The ``--format`` choices."""
    return tuple(FORMATS)


def extension_list() -> str:
    """``".csv/.txt/.asc, .xyz, …"``: the suffixes for help texts and messages."""
    return ", ".join("/".join(f.extensions) for f in FORMATS.values())


def for_path(path: Path, name: Optional[str] = None) -> Format:
    """The format named ``name``, else the one of ``path``'s suffix.

    Raises
    ------
    UrushiInputError
        Unknown name or suffix; the message lists the known ones.
    """
    key = name if name is not None else EXTENSIONS.get(path.suffix.lower())
    if key not in FORMATS:
        what = f"format {name!r}" if name is not None else f"height-map format {path.suffix!r}"
        raise UrushiInputError(f"{path.name}: unknown {what}; use {extension_list()} "
                               f"(or --format {'|'.join(FORMATS)})")
    return FORMATS[key]


def docs_table() -> str:
    """The Markdown table of every format for docs/roughness.md (kept equal to it by a test)."""
    rule = {UNITS_FROM_FILE: "from the file", UNITS_GIVEN: "`--height-unit`, `--pitch-um`",
            UNITS_XYZ: "`--height-unit`, `--xy-unit`"}
    rows = ["| format (`--format`) | extensions | units and pitch | reader | what is checked |",
            "|---|---|---|---|---|"]
    rows += [f"| {f.title} (`{f.name}`) | {' '.join(f'`{e}`' for e in f.extensions)} | {rule[f.units]} | "
             f"{f.reader} | {f.checked} |" for f in FORMATS.values()]
    return "\n".join(rows) + "\n"
