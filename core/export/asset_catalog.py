"""Asset-library bookkeeping without Blender: catalogs, tags and the catalog file (docs/materials.md).

Blender groups assets in *catalogs* listed in ``blender_assets.cats.txt`` at the root of an
asset library folder, one line ``UUID:catalog/path:simple name`` per catalog. Published
samples go under ``Urushi Measured/<Kind>``; the UUID of a path is derived from the path
(UUID 5), so publishing again files the assets in the same catalogs, and a catalog the user
already has for that path keeps the user's UUID.

Tags let the Asset Browser's search find a sample by kind, source, gloss and m range. The gloss
words are Urushi's own labels on the Beckmann m (eq. 10), chosen on the paper's samples:
``glossy`` below m = 0.01 (plates C, acrylic, PVC: 0.0022–0.0029), ``semi-gloss`` to 0.05
(plate D, towel holder, sake cup: 0.011–0.030), ``matte`` above. The m range is a
half-decade bin (log domain).

Example
-------
>>> tags_for(kind="lacquer", source="from the paper", m=0.00287)
['lacquer', 'from the paper', 'glossy', 'm 0.001–0.003']
"""

from __future__ import annotations

import math
import uuid
from typing import Iterable

#: Root catalog of every published sample, and the asset library's name in the preferences.
CATALOG_ROOT = "Urushi Measured"
#: Blender's catalog-definition file name, at the root of an asset library folder.
CATALOG_FILE = "blender_assets.cats.txt"
_HEADER = ("# This is an Asset Catalog Definition file for Blender.\n#\n"
           "# Empty lines and lines starting with `#` will be ignored.\n"
           "# The first non-ignored line should be the version indicator.\n"
           '# Other lines are of the format "UUID:catalog/path/for/assets:simple catalog name"\n\n'
           "VERSION 1\n\n")
_NAMESPACE = uuid.UUID("6f0d6c6e-7572-7573-6869-000000000018")
#: Upper edges of the half-decade m bins (log domain).
_M_EDGES = (0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0)
#: (upper m, label) of the gloss words.
_GLOSS = ((0.01, "glossy"), (0.05, "semi-gloss"), (math.inf, "matte"))


def catalog_path(kind: str) -> str:
    """Catalog of a sample of ``kind``: ``"Urushi Measured/Lacquer"``."""
    return f"{CATALOG_ROOT}/{(kind.strip() or 'other').replace('/', '-').title()}"


def catalog_uuid(path: str) -> str:
    """Stable UUID (version 5) of a catalog path."""
    return str(uuid.uuid5(_NAMESPACE, path))


def m_range(m: float) -> str:
    """Half-decade bin of ``m``: ``"m 0.01–0.03"`` (below 0.001: ``"m < 0.001"``; m = 1 in the last bin)."""
    if m < _M_EDGES[0]:
        return f"m < {_M_EDGES[0]:g}"
    for lower, upper in zip(_M_EDGES, _M_EDGES[1:]):
        if m < upper:
            return f"m {lower:g}–{upper:g}"
    return f"m {_M_EDGES[-2]:g}–{_M_EDGES[-1]:g}"


def tags_for(*, kind: str, source: str, m: float) -> list[str]:
    """Asset tags of one sample: kind, source, gloss word, m range."""
    gloss = next(label for upper, label in _GLOSS if m < upper)
    return [kind or "other", source, gloss, m_range(m)]


def parse_catalogs(text: str) -> dict[str, str]:
    """``{catalog path: UUID}`` of a catalog-definition file (comments and VERSION skipped)."""
    out: dict[str, str] = {}
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith(("#", "VERSION")):
            continue
        parts = line.split(":", 2)
        if len(parts) >= 2:
            out.setdefault(parts[1], parts[0])
    return out


def merged_catalogs(existing: str, paths: Iterable[str]) -> tuple[str, dict[str, str]]:
    """The catalog file with ``paths`` (and their parents) added; and ``{path: UUID}`` for them.

    Lines of ``existing`` are kept as they are; a path already defined keeps its UUID.
    """
    known = parse_catalogs(existing)
    wanted: list[str] = []
    for path in paths:
        parts = path.split("/")
        wanted += ["/".join(parts[:i]) for i in range(1, len(parts) + 1)]
    text = existing if existing.strip() else _HEADER
    if text and not text.endswith("\n"):
        text += "\n"
    for path in dict.fromkeys(wanted):
        if path not in known:
            known[path] = catalog_uuid(path)
            text += f"{known[path]}:{path}:{path.replace('/', '-')}\n"
    return text, {path: known[path] for path in wanted}
