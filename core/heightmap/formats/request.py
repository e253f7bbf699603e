"""What a caller said about units, after the format's unit rule accepted it (:func:`..readers.load`)."""

from __future__ import annotations

import dataclasses
from typing import Optional

from .. import x3p


@dataclasses.dataclass(frozen=True)
class Request:
    """Units for readers of formats without their own.

    Attributes
    ----------
    height_unit
        Unit of bare heights (``nm``, ``um``, ``mm``, ``m``), or None for formats with units.
    pitch_m
        ``(dx, dy)`` in metres for grids, ``.npy`` and images; None otherwise.
    xy_unit
        Unit of the coordinates of an XYZ list.
    max_bytes
        Largest number of bytes an x3p archive may inflate to.

    Examples
    --------
    >>> Request(height_unit="um", pitch_m=(2e-6, 2e-6)).pitch_m
    (2e-06, 2e-06)
    """

    height_unit: Optional[str] = None
    pitch_m: Optional[tuple[float, float]] = None
    xy_unit: Optional[str] = None
    max_bytes: int = x3p.MAX_BYTES
