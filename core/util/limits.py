"""Resource limits: refuse inputs that would need more memory than the user allows.

One limit for the whole package, read from the environment variable
``URUSHI_MAX_MEMORY_GIB`` (GiB, default :data:`DEFAULT_MAX_MEMORY_GIB`) each time it is
checked, so a script, the command line (``URUSHI_MAX_MEMORY_GIB=8 urushi roughness …``) and
Blender (set it before starting Blender) all use the same setting.

Callers estimate the peak of the step they are about to start from the input's size
(documented bytes per point or per photosite, measured in docs/reliability.md) and call
:func:`check_memory` *before* allocating, so a too-large input fails in milliseconds with
a message that names the estimate and the remedy, instead of swapping or being killed.
"""

from __future__ import annotations

import math
import os

from .errors import UrushiInputError

#: Environment variable that sets the limit, in GiB (a decimal number > 0).
ENV_VAR = "URUSHI_MAX_MEMORY_GIB"
#: The limit when the variable is not set: the issue's "works within 2 GiB".
DEFAULT_MAX_MEMORY_GIB = 2.0
_GIB = float(1 << 30)


def max_memory_bytes() -> int:
    """The current limit in bytes (``URUSHI_MAX_MEMORY_GIB`` or the default).

    Raises
    ------
    UrushiInputError
        The variable is set but is not a positive, finite number.
    """
    raw = os.environ.get(ENV_VAR, "").strip()
    if not raw:
        return int(DEFAULT_MAX_MEMORY_GIB * _GIB)
    try:
        gib = float(raw)
    except ValueError:
        gib = float("nan")
    if not (math.isfinite(gib) and gib > 0):
        raise UrushiInputError(f"{ENV_VAR}={raw!r} is not a positive number of GiB; set it to e.g. 2 or 8, "
                               "or unset it for the default of 2 GiB")
    return int(gib * _GIB)


def check_memory(n_bytes_estimate: float, what: str) -> None:
    """Refuse a step whose estimated peak memory exceeds the limit.

    Parameters
    ----------
    n_bytes_estimate
        Estimated peak of the step in bytes (from the input's size, before allocating).
    what
        The step and its input, for the message, e.g. ``"normals of the 4001 x 4001 height map"``.

    Raises
    ------
    UrushiInputError
        The estimate exceeds :func:`max_memory_bytes`; the message gives both in GiB and the
        remedies (crop or subsample the input, or raise ``URUSHI_MAX_MEMORY_GIB``).
    """
    limit = max_memory_bytes()
    if n_bytes_estimate > limit:
        need = n_bytes_estimate / _GIB
        raise UrushiInputError(f"{what} needs about {need:.2f} GiB of memory, more than the limit of "
                               f"{limit / _GIB:.2f} GiB; crop or subsample the input, or raise the limit with "
                               f"{ENV_VAR}={math.ceil(need * 1.25 * 10) / 10:g}")
