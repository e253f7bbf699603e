"""Reading the JSON files Urushi writes (libraries, calibrations, capture descriptions).

One reader so that every such file fails the same way: a clear one-line
:class:`~urushi.core.util.errors.UrushiInputError` naming the file, what is wrong and the remedy,
whether the file is not JSON, not text at all (e.g. a binary renamed ``.json``), hostile (nested
thousands deep, a 5000-digit number, a 1 GB string, ``NaN``), not a regular file, or missing.
Urushi's own files are small and flat; the bounds below are far beyond any of them.
"""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path
from typing import Any

from .errors import UrushiInputError
from .paths import what_is

#: Largest JSON file read [bytes]; a library of 10 000 samples is about 10 MB.
MAX_BYTES = 64 << 20
#: Deepest nesting of objects and lists (Urushi writes at most 4 levels).
MAX_DEPTH = 32
#: Longest text value or key [characters] (notes and settings are far shorter).
MAX_TEXT = 128 << 10
#: Most digits of an integer literal (Python refuses more than 4300 anyway, with a traceback).
MAX_INT_DIGITS = 20


class _Refused(ValueError):
    """A literal the reader refuses (NaN, Infinity, a huge integer)."""


def _constant(name: str) -> Any:
    raise _Refused(f"{name} is not a JSON number (write a finite number, or null)")


def _integer(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INT_DIGITS:
        raise _Refused(f"an integer of {len(text)} digits (at most {MAX_INT_DIGITS})")
    return int(text)


def _check_shape(value: Any) -> str | None:
    """What exceeds the bounds in a parsed value (depth, text length), walked without recursion."""
    stack = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, str):
            if len(item) > MAX_TEXT:
                return f"a text of {len(item)} characters (at most {MAX_TEXT})"
            continue
        if isinstance(item, (dict, list)):
            if depth > MAX_DEPTH:
                return f"nesting deeper than {MAX_DEPTH} levels"
            children = [*item.keys(), *item.values()] if isinstance(item, dict) else item
            stack.extend((child, depth + 1) for child in children)
    return None


def read_text(path: str | os.PathLike, remedy: str, max_bytes: int = MAX_BYTES) -> str:
    """The UTF-8 text of the regular file ``path``, read to at most ``max_bytes``.

    Raises
    ------
    UrushiInputError
        Not a regular file (a FIFO, a device, a folder, a symlink loop), too large, not UTF-8.
    FileNotFoundError
        The file does not exist (the CLI reports it as bad input).
    """
    path = Path(path)
    problem = what_is(path)
    if problem == "no such file":
        raise FileNotFoundError(errno.ENOENT, "No such file or directory", str(path))
    if problem is not None:
        raise UrushiInputError(f"{path}: {problem}; {remedy}")
    with open(path, "rb") as fh:  # a regular file: the read ends
        raw = fh.read(max_bytes + 1)
    if len(raw) > max_bytes:
        raise UrushiInputError(f"{path}: larger than {max_bytes >> 20} MiB, not an Urushi file; {remedy}")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise UrushiInputError(f"{path}: not a text file (not UTF-8 at byte {exc.start}); {remedy}") from None


def read_json(path: str | os.PathLike, remedy: str) -> Any:
    """Parse the JSON file at ``path``.

    Parameters
    ----------
    path
        The file.
    remedy
        What the user should do instead, appended to the error message
        (e.g. ``"give a file written by `urushi calibrate -o`"``).

    Raises
    ------
    UrushiInputError
        The file is not a regular file, too large, not UTF-8 text, not valid JSON, or beyond
        the bounds :data:`MAX_DEPTH`, :data:`MAX_TEXT`, :data:`MAX_INT_DIGITS`.
    FileNotFoundError
        The file does not exist (the CLI reports it as bad input).

    Example
    -------
    >>> import tempfile; p = Path(tempfile.mkdtemp()) / "x.json"; _ = p.write_text('{"a": NaN}')
    >>> read_json(p, "fix it")
    Traceback (most recent call last):
    ...
    urushi.core.util.errors.UrushiInputError: ...x.json: not valid JSON (NaN is not a JSON number (write a finite number, or null)); fix it
    """
    path = Path(path)
    text = read_text(path, remedy)
    try:
        value = json.loads(text, parse_constant=_constant, parse_int=_integer)
    except json.JSONDecodeError as exc:
        raise UrushiInputError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno}); {remedy}") from None
    except _Refused as exc:
        raise UrushiInputError(f"{path}: not valid JSON ({exc}); {remedy}") from None
    except RecursionError:
        raise UrushiInputError(f"{path}: not valid JSON (nesting deeper than {MAX_DEPTH} levels); {remedy}") from None
    problem = _check_shape(value)
    if problem:
        raise UrushiInputError(f"{path}: not an Urushi JSON file ({problem}); {remedy}")
    return value
