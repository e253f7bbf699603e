"""Base for result dataclasses: frozen, with ``to_dict()`` giving plain JSON types.

The keys of ``to_dict()`` are the keys of the CLI's ``--json`` output (docs/design.md).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np


def to_jsonable(value: Any) -> Any:
    """Convert numpy scalars/arrays, paths, tuples and nested dataclasses to JSON types.

    Non-finite floats become ``None`` (JSON has no NaN); arrays become lists.
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)
                if f.metadata.get("json", True)}
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, Path):
        return str(value)
    return value


class ResultMixin:
    """Mixin for frozen result dataclasses.

    Fields declared with ``dataclasses.field(metadata={"json": False})`` (large arrays such
    as normal maps or profiles) are left out of ``to_dict()``.
    """

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dictionary of the result (the CLI's ``--json`` object)."""
        return to_jsonable(self)
