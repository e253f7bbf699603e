"""Exceptions that separate a user's bad input from a bug in Urushi.

The command line maps :class:`UrushiInputError` to exit status 2 with one line
``urushi: error: ...``; operators map it to ``self.report({'ERROR'}, ...)``.
Anything else is an internal error (exit status 1, traceback, request to report it).
"""

from __future__ import annotations

import os


class UrushiError(Exception):
    """Base class of every error Urushi raises on purpose."""


class UrushiInputError(UrushiError, ValueError):
    """The input cannot be used; the message says what is wrong and what to do.

    Messages are one sentence, name the offending file or option, and end with the
    remedy, e.g. ``"heights.csv: 1 x 1 grid, need at least 3 x 3 points; check the delimiter"``.
    """


def file_error(path: str | os.PathLike, what: str) -> UrushiInputError:
    """The input error for a defect of one file: ``"<file name>: <what>"``.

    >>> str(file_error("/data/scan.x3p", "main.xml is missing"))
    'scan.x3p: main.xml is missing'
    """
    return UrushiInputError(f"{os.path.basename(os.fspath(path))}: {what}")


class UrushiDependencyError(UrushiError, ImportError):
    """An optional dependency is missing; the message says how to install it."""


class UrushiWarning(UserWarning):
    """Something the user should know about a result that is still usable.

    Raised with ``warnings.warn(message, UrushiWarning)`` deep in core code that has no
    warning callback; the CLI prints it as one ``urushi: warning: ...`` line.
    """
