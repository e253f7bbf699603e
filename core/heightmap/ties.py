"""The PCA tie uncertainty ``R_tie_range``: R over every equally near choice of neighbours.

On a square grid the 6th neighbour of k = 6 PCA is one of four equidistant diagonals; which
one moves R by up to 4.5 % on real scans, and MATLAB's ``pcnormals`` does not document its
tie rule. Urushi uses the first diagonal counter-clockwise from +x, ``(+1,+1)``
(:func:`.pca.tie_choices`), and reports the range of R over all choices as a systematic
uncertainty next to R.

Estimate: the default choice's normals are those of the result; each other choice is
computed on a subsample of rows (every s-th row of the analysis region, s chosen so that at
most :data:`TIE_SAMPLE_POINTS` points are evaluated, all columns kept) and its R taken as
``R + (R_choice,sub − R_default,sub)``: the shift between choices is measured on the same
points, so the subsample's own sampling error largely cancels. With s = 1 (maps up to
:data:`TIE_SAMPLE_POINTS` points) it is exact. Its error on a 1001² random surface is in
``tests/core/test_heightmap_ties.py``.
"""

from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np

from . import pca as _pca
from . import statistics as _stats

#: Largest number of grid points (rows × columns) evaluated per alternative choice.
TIE_SAMPLE_POINTS = 60_000


def tie_range(deviation: np.ndarray, mask: np.ndarray, pitch: tuple[float, float], k: int, normals: np.ndarray,
              used: np.ndarray, inside: np.ndarray, R: float, sample_points: int = TIE_SAMPLE_POINTS) -> Optional[dict]:
    """R over every tie choice of k-nearest PCA (module docstring); None when there is no tie.

    Parameters
    ----------
    deviation, mask
        Detrended heights (metres) and their valid points, ``(ny, nx)``.
    pitch
        ``(dx, dy)`` in metres.
    k
        PCA neighbours.
    normals, used
        The result's normals (default choice) and the points that entered R.
    inside
        The analysis region (after detrending).
    R
        The result's R.
    sample_points
        Points per choice at most (sets the row step).

    Returns
    -------
    dict or None
        ``range`` [min, max] of R, ``choice`` (label of the default), ``choices`` {label: R},
        ``rows_step`` s and ``n_sample`` (points of the subsample in R, default choice).

    Examples
    --------
    >>> z = np.random.default_rng(0).normal(size=(30, 30)) * 1e-7
    >>> m = np.ones(z.shape, bool)
    >>> from urushi.core.heightmap.pca import pca_normals
    >>> n, ok = pca_normals(z, m, (1e-6, 1e-6), 6)
    >>> t = tie_range(z, m, (1e-6, 1e-6), 6, n, ok, m, _stats.spread(n, ok).R)
    >>> t["choice"], len(t["choices"]), t["rows_step"]
    ('(+1,+1)', 4, 1)
    """
    choices = _pca.tie_choices(pitch, k)
    if len(choices) < 2:
        return None
    rows = np.flatnonzero(inside.any(axis=1))
    step = max(1, math.ceil(rows.size * inside.shape[1] / sample_points))
    rows = rows[::step]
    base = _stats.spread(normals[rows], used[rows])
    estimates: dict[str, Any] = {choices[0][0]: R}
    for label, order in choices[1:]:
        n_c, ok_c = _pca.pca_normals(deviation, mask, pitch, k, candidates=order, rows=rows)
        estimates[label] = R + (_stats.spread(n_c, ok_c & inside[rows]).R - base.R)
    values = list(estimates.values())
    return {"range": [min(values), max(values)], "choice": choices[0][0], "choices": estimates,
            "rows_step": step, "n_sample": base.n}
