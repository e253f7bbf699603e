"""One validator for every number a user gives: finite, in range, and bounded work.

:func:`number` and :func:`integer` build argparse ``type=`` callables (also usable on file
fields through :func:`check_number`), so that ``--distance-mm inf``, ``--ior 1``,
``--noise-nm -5`` or ``--k 1000000`` fail while the arguments are parsed, in milliseconds, with
one line that names the option, the value and the valid range, instead of an overflow, a hang
or a traceback deep in the computation (issue 15, "resources and numbers").

Example
-------
>>> distance = number(lo=0.0, lo_open=True, what="a distance in mm")
>>> distance("1160")
1160.0
>>> distance("inf")
Traceback (most recent call last):
...
argparse.ArgumentTypeError: 'inf' is not a finite number; give a distance in mm > 0
"""

from __future__ import annotations

import argparse
import math
from typing import Any, Callable, Optional

from .errors import UrushiInputError


def _range_text(lo: Optional[float], hi: Optional[float], lo_open: bool, hi_open: bool) -> str:
    """`` in (0, 1]``-style text of the bounds, with its leading space ("" when unbounded)."""
    return (" " + _bounds(lo, hi, lo_open, hi_open)).rstrip()


def _bounds(lo: Optional[float], hi: Optional[float], lo_open: bool, hi_open: bool) -> str:
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g}"
    if hi is not None:
        return f"{'<' if hi_open else '<='} {hi:g}"
    return ""


def range_problem(value: float, lo: Optional[float] = None, hi: Optional[float] = None,
                  lo_open: bool = False, hi_open: bool = False) -> Optional[str]:
    """``None`` if ``value`` is finite and within the bounds, else what is wrong with it."""
    if not math.isfinite(value):
        return "is not a finite number"
    if lo is not None and (value < lo or (lo_open and value == lo)):
        return "is out of range"
    if hi is not None and (value > hi or (hi_open and value == hi)):
        return "is out of range"
    return None


def number(lo: Optional[float] = None, hi: Optional[float] = None, *, lo_open: bool = False,
           hi_open: bool = False, what: str = "a number") -> Callable[[str], float]:
    """An argparse type: a finite float within ``[lo, hi]`` (``lo_open``/``hi_open``: exclusive).

    Parameters
    ----------
    lo, hi
        Bounds (None: unbounded on that side); NaN and ±inf are always refused.
    what
        What the option is, with its unit, for the message ("a distance in mm").
    """
    bounds = _range_text(lo, hi, lo_open, hi_open)

    def parse(text: str) -> float:
        try:
            value = float(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(f"{text!r} is not a number; give {what}{bounds}") from None
        problem = range_problem(value, lo, hi, lo_open, hi_open)
        if problem:
            raise argparse.ArgumentTypeError(f"{text!r} {problem}; give {what}{bounds}")
        return value

    parse.__name__ = "number"
    return parse


def integer(lo: Optional[int] = None, hi: Optional[int] = None, *, what: str = "a whole number") -> Callable[[str], int]:
    """An argparse type: an integer within ``[lo, hi]`` (the bound keeps the work it sizes finite)."""
    bounds = _range_text(lo, hi, False, False)

    def parse(text: str) -> int:
        try:
            value = int(text.strip()) if len(text) <= 20 else None
        except ValueError:
            value = None
        if value is None:
            raise argparse.ArgumentTypeError(f"{text[:40]!r} is not a whole number; give {what}{bounds}")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(f"{value} is out of range; give {what}{bounds}")
        return value

    parse.__name__ = "integer"
    return parse


def check_number(origin: str, key: str, value: Any, lo: Optional[float] = None, hi: Optional[float] = None,
                 *, lo_open: bool = False, hi_open: bool = False, what: str = "a number") -> float:
    """A number field of a file: a JSON number (not a string, not true/false), finite, in range.

    Raises
    ------
    UrushiInputError
        ``"cal.json: c1 = 0: is out of range; give the slope > 0"``-style, naming file and key.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise UrushiInputError(f"{origin}: {key} = {_short(value)} is not a number; write {what}"
                               f"{_range_text(lo, hi, lo_open, hi_open)} (without quotes)")
    try:
        as_float = float(value)
    except OverflowError:
        as_float = math.inf
    problem = range_problem(as_float, lo, hi, lo_open, hi_open)
    if problem:
        raise UrushiInputError(f"{origin}: {key} = {_short(value)} {problem}; write {what}"
                               f"{_range_text(lo, hi, lo_open, hi_open)}")
    return as_float


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."
