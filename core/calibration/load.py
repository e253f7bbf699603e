"""One way to get a calibration from a file: the one loader every layer uses.

A user may point any ``--calibration`` option (or the panel's Calibration field) at either
a calibration JSON (``urushi calibrate -o``) or a sample library / pairs file, which is then
calibrated on the spot (eq. 13). No file means the paper's line (:data:`regression.PAPER`).
"""

from __future__ import annotations

import json
from os import PathLike
from pathlib import Path

from . import library, regression


def load_calibration(path: str | PathLike | None) -> regression.Calibration:
    """The calibration in ``path`` (calibration file, or a library or pairs file to calibrate).

    Parameters
    ----------
    path
        A calibration JSON, a library JSON, a pairs CSV, or None for the paper's eq. 13.

    Returns
    -------
    regression.Calibration

    Examples
    --------
    >>> load_calibration(None) is regression.PAPER
    True
    """
    if path is None or str(path) == "":
        return regression.PAPER
    p = Path(path)
    if p.suffix.lower() == ".json":
        try:
            fmt = json.loads(p.read_text(encoding="utf-8")).get("format")
        except (json.JSONDecodeError, AttributeError, UnicodeDecodeError, OSError):
            fmt = None  # let the reader below name what is wrong with the file
        if fmt == library.FORMAT:
            return library.calibrate(library.load(p))
        return regression.Calibration.load(p)
    return library.calibrate(library.read_any(p))
