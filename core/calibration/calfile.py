"""The calibration file's fields, checked for type and range before any is used.

A calibration JSON (``urushi calibrate -o``, docs/calibration.md) is read back by
:meth:`~urushi.core.calibration.regression.Calibration.from_dict`; :func:`check_file_dict`
runs first so that a hand-edited or damaged file (``"c1": "0.08"``, ``"c1": 0``, ``NaN``,
``"version": null``, ``"data": [1, 2]``) is one clear error naming the file and the key,
never a traceback or a silently wrong prediction.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from ..util.errors import UrushiInputError
from ..util.numbers import check_number

#: Keys that hold a number or null (null: unknown, e.g. the paper's c0 standard error).
_NULLABLE = ("c0_stderr", "c1_stderr", "c0_c1_cov", "residual_sd", "R_center", "m_center", "var_center",
             "new_observation_variance", "deming_ratio")
_TEXT = ("method", "source", "note")
_REMEDY = "recreate it with `urushi calibrate ... -o FILE`"


def _int(origin: str, key: str, value: Any, lo: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise UrushiInputError(f"{origin}: {key} = {value!r:.40} must be a whole number >= {lo}; {_REMEDY}")


def _data(origin: str, data: Any) -> None:
    if data is None:
        return
    if not isinstance(data, Mapping):
        raise UrushiInputError(f"{origin}: data must be an object with lists R, m and labels, "
                               f"not {type(data).__name__}; {_REMEDY}")
    lists = {key: data.get(key, []) for key in ("R", "m", "labels")}
    for key, values in lists.items():
        if not isinstance(values, list):
            raise UrushiInputError(f"{origin}: data.{key} must be a list; {_REMEDY}")
    for i, value in enumerate(lists["R"]):
        check_number(origin, f"data.R[{i}]", value, 0.0, 1.0, what="a roughness R")
    for i, value in enumerate(lists["m"]):
        check_number(origin, f"data.m[{i}]", value, 0.0, 1.0, lo_open=True, what="a Beckmann m")
    if not all(isinstance(label, str) for label in lists["labels"]):
        raise UrushiInputError(f"{origin}: data.labels must be a list of texts; {_REMEDY}")
    if len(lists["R"]) != len(lists["m"]):
        raise UrushiInputError(f"{origin}: data.R has {len(lists['R'])} values, data.m {len(lists['m'])}; {_REMEDY}")


def check_file_dict(d: Any, origin: str) -> None:
    """Refuse a calibration file object whose fields have the wrong type or an impossible value.

    Parameters
    ----------
    d
        The parsed JSON.
    origin
        The file, for messages.

    Raises
    ------
    UrushiInputError
        E.g. ``"cal.json: c1 = 0: the slope of eq. 13 is zero, so R cannot be predicted from m; ..."``.

    Example
    -------
    >>> check_file_dict({"version": 1, "c0": 0.0, "c1": 0.0}, "cal.json")
    Traceback (most recent call last):
    ...
    urushi.core.util.errors.UrushiInputError: cal.json: c1 = 0.0: the slope of eq. 13 must not be zero (m would not depend on R); recreate it with `urushi calibrate ... -o FILE`
    """
    if not isinstance(d, Mapping):
        raise UrushiInputError(f"{origin}: a calibration file is one JSON object; {_REMEDY}")
    _int(origin, "version", d.get("version"), 1)
    check_number(origin, "c0", d.get("c0"), -10.0, 10.0, what="the intercept of eq. 13")
    c1 = check_number(origin, "c1", d.get("c1"), -1e3, 1e3, what="the slope of eq. 13")
    if c1 == 0.0:
        raise UrushiInputError(f"{origin}: c1 = {d['c1']!r}: the slope of eq. 13 must not be zero "
                               f"(m would not depend on R); {_REMEDY}")
    for key in _NULLABLE:
        if d.get(key) is not None:
            check_number(origin, key, d[key], what="a number or null")
    for key, lo, hi in (("r", -1.0, 1.0), ("r2", 0.0, 1.0)):
        if d.get(key) is not None:
            check_number(origin, key, d[key], lo, hi, what="a correlation")
    for key, lo in (("n", 2), ("dof", 0)):
        if key in d:
            _int(origin, key, d[key], lo)
    for key in _TEXT:
        if key in d and not isinstance(d[key], str):
            raise UrushiInputError(f"{origin}: {key} must be a text, not {type(d[key]).__name__}; {_REMEDY}")
    if "intervals_available" in d and not isinstance(d["intervals_available"], bool):
        raise UrushiInputError(f"{origin}: intervals_available must be true or false; {_REMEDY}")
    span = d.get("calibrated_R_range")
    if span is not None:
        if not isinstance(span, list) or len(span) != 2:
            raise UrushiInputError(f"{origin}: calibrated_R_range must be [low, high] or null; {_REMEDY}")
        low, high = (check_number(origin, "calibrated_R_range", v, 0.0, 1.0, what="a roughness R") for v in span)
        if not low <= high or math.isnan(low):
            raise UrushiInputError(f"{origin}: calibrated_R_range {span} is not [low, high]; {_REMEDY}")
    _data(origin, d.get("data"))
