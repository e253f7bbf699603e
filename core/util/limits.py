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
from typing import Callable
import os

from .errors import UrushiInputError

#: Environment variable that sets the limit, in GiB (a decimal number > 0).
ENV_VAR = "URUSHI_MAX_MEMORY_GIB"
#: The limit when the variable is not set: the issue's "works within 2 GiB".
DEFAULT_MAX_MEMORY_GIB = 2.0
#: The largest limit that means anything (1 PiB): larger values overflow the byte count.
MAX_SETTING_GIB = float(1 << 20)
_GIB = float(1 << 30)
#: Blender's preference "Memory limit" sets this (GiB) inside Blender; the variable still wins.
_session_gib: float | None = None
#: Or a function that reads the limit (GiB or None) when it is needed: Blender's preference, read
#: where it is stored (a property update callback would do, but bpy 4.2 crashes at exit with one).
_session_source: Callable[[], float | None] | None = None


def set_session_source(source: Callable[[], float | None] | None) -> None:
    """Read the process's limit from ``source()`` (GiB, or None for the default) each time."""
    global _session_source
    _session_source = source


def set_session_limit(gib: float | None) -> None:
    """Set the limit for this process (Blender's preference), or clear it with ``None``.

    ``URUSHI_MAX_MEMORY_GIB``, when set, still takes precedence (a script's explicit choice).
    """
    global _session_gib
    if gib is not None and not (math.isfinite(gib) and 0 < gib <= MAX_SETTING_GIB):
        raise UrushiInputError(f"memory limit {gib!r} GiB: give a positive number up to {MAX_SETTING_GIB:.0f}")
    _session_gib = None if gib is None else float(gib)


def max_memory_bytes() -> int:
    """The current limit in bytes (``URUSHI_MAX_MEMORY_GIB`` or the default).

    Raises
    ------
    UrushiInputError
        The variable is set but is not a positive, finite number.
    """
    raw = os.environ.get(ENV_VAR, "").strip()
    if not raw:
        session = _session_source() if _session_source is not None else _session_gib
        return int((session or DEFAULT_MAX_MEMORY_GIB) * _GIB)
    try:
        gib = float(raw)
    except ValueError:
        gib = float("nan")
    if not (math.isfinite(gib) and 0 < gib <= MAX_SETTING_GIB):
        raise UrushiInputError(f"{ENV_VAR}={raw[:40]!r} is not a positive number of GiB up to {MAX_SETTING_GIB:.0f}; "
                               "set it to e.g. 2 or 8, or unset it for the default of 2 GiB")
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


def check_window(half_width_points: float, shape: tuple[int, ...], what: str) -> None:
    """Refuse a filter window that reaches past the whole map (its work grows with the window).

    Parameters
    ----------
    half_width_points
        Half width of the filter kernel in grid points along the larger axis (e.g. 4σ of a
        Gaussian), computed from the option and the pitch before any filtering.
    shape
        The map's shape in points.
    what
        The option, e.g. ``"--detrend gaussian:1e9"``.

    Raises
    ------
    UrushiInputError
        The half width exceeds the map's larger side: nothing of the map would survive the
        border, and the kernel alone could need more memory and time than the map.

    Example
    -------
    >>> check_window(60, (48, 48), "--detrend gaussian:80")
    Traceback (most recent call last):
    ...
    urushi.core.util.errors.UrushiInputError: --detrend gaussian:80: the filter reaches 60 points from each point, more than the 48 x 48 map; use a smaller window or cutoff
    """
    if not math.isfinite(half_width_points) or half_width_points > max(shape):
        reach = f"{half_width_points:.3g}" if half_width_points < 1e6 or not math.isfinite(half_width_points) \
            else f"{half_width_points:.2e}"
        raise UrushiInputError(f"{what}: the filter reaches {reach} points from each point, more than the "
                               f"{' x '.join(map(str, shape))} map; use a smaller window or cutoff")
