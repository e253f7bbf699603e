"""Progress reporting for long computations, independent of where it is shown.

Core functions that can take more than a second accept ``progress: ProgressCallback | None``
and call it with a fraction in [0, 1] and a short message. The CLI prints these to stderr;
Blender operators forward them to ``window_manager.progress_update`` and the status bar.
A callback may raise :class:`Cancelled` to stop the work (Esc in a modal operator).
"""

from __future__ import annotations

from typing import Callable, Optional

ProgressCallback = Callable[[float, str], None]


class Cancelled(Exception):
    """Raised by a progress callback to cancel the computation that called it."""


def report(progress: Optional[ProgressCallback], fraction: float, message: str) -> None:
    """Call ``progress`` if given; a ``None`` callback costs nothing."""
    if progress is not None:
        progress(min(max(float(fraction), 0.0), 1.0), message)
