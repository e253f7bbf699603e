"""One way to get a calibration from a file: the one loader every layer uses.

A user may point any ``--calibration`` option (or the panel's Calibration field) at either
a calibration JSON (``urushi calibrate -o``) or a sample library / pairs file, which is then
calibrated on the spot (eq. 13). No file means the paper's line (:data:`regression.PAPER`).
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path

from ..util.errors import UrushiInputError
from ..util.jsonfile import read_json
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
        d = read_json(p, "give a file written by `urushi calibrate -o`, or a sample library")
        if isinstance(d, dict) and d.get("format") == library.FORMAT:
            return library.calibrate(library.validate(d, origin=str(p)))
        if not isinstance(d, dict):
            raise UrushiInputError(f"{p}: not a calibration object; give a file written by `urushi calibrate -o`")
        return regression.Calibration.from_dict(d, origin=str(p))
    return library.calibrate(library.read_any(p))
