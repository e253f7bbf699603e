"""issue 17: the fused/banded passes leave every number of ``roughness()`` as it was (≤ 1e-12 relative).

The record (tests/data/heightmap_reference/results.json) was written by the implementation before
the passes were fused, on seeded surfaces with and without NaN holes, crop + region, every detrend
(border drop and keep) and estimator, both Sdq difference schemes, and one map over 250k points
(the noise and anisotropy subsamples). ``python tests/core/test_heightmap_speed_identity.py``
rewrites the record — only when the arithmetic is meant to change.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

RECORD = Path(__file__).resolve().parents[1] / "data" / "heightmap_reference" / "results.json"
DETRENDS = (("none", "drop"), ("plane", "drop"), ("poly:2", "drop"), ("moving-average:7", "drop"),
            ("moving-average:7", "keep"), ("gaussian:20", "drop"))
ESTIMATORS = (("pca", 6), ("pca", 9), ("gradient", 6), ("plane3x3", 6))
LAYOUTS = ("full", "holes", "crop-region")
#: Over 250k points with holes: the noise and anisotropy subsamples and many bands of rows.
LARGE = (("plane", "drop", "gradient", 6), ("plane", "drop", "pca", 6), ("moving-average:7", "keep", "gradient", 6))
KEYS = ("R", "Sdq", "Sq_m", "Sa_m", "n_valid", "noise_sigma_m", "R_u", "R_v", "anisotropy_stderr", "R_tie_range",
        "n_without_normal", "n_border_dropped")


def surface(layout: str, seed: int) -> tuple[np.ndarray, dict]:
    """Heights (m, NaN holes for ``holes``) of a seeded rough tilted surface and the extra options."""
    from urushi.core.synthetic import surfaces as S

    ny, nx = (281, 960) if layout == "large" else (67, 83)
    s = S.random_surface((ny, nx), target_R=0.05, correlation_length=8e-6, seed=seed)
    y, x = np.mgrid[0:ny, 0:nx]
    z = s.z + 2e-8 * x + 1e-8 * y + np.random.default_rng(seed).normal(0, 2e-9, (ny, nx))
    if layout in ("holes", "large"):
        z = z.copy()
        z[np.random.default_rng(seed + 100).random((ny, nx)) < 0.03] = np.nan
        z[20:24, 30:37] = np.nan
    opts = {"crop": (3, 2, 75, 60), "region": (10, 8, 50, 40)} if layout == "crop-region" else {}
    return z, opts


def cases():
    """``(layout, seed, detrend, border, estimator, k, sdq)`` of every recorded case."""
    for layout in LAYOUTS:
        for seed in (1, 2):
            for detrend, border in DETRENDS:
                for est, k in ESTIMATORS:
                    for sdq in ("central", "forward") if est == "gradient" else ("central",):
                        yield layout, seed, detrend, border, est, k, sdq
    for detrend, border, est, k in LARGE:
        yield "large", 1, detrend, border, est, k, "central"


def result(case: tuple) -> dict:
    """The recorded numbers of one case (today's implementation)."""
    from urushi.core import heightmap

    layout, seed, detrend, border, est, k, sdq = case
    z, opts = surface(layout, seed)
    res = heightmap.roughness(z, (2e-6, 2e-6), detrend=detrend, border=border, normals=est, k=k,
                              sdq_differences=sdq, keep_arrays=False, **opts)
    row = {key: getattr(res, key) for key in KEYS}
    row["n0"] = list(res.n0)
    return row


def key(case: tuple) -> str:
    return "|".join(map(str, case))


def results() -> dict[str, dict]:
    """Every case's numbers, keyed ``layout|seed|detrend|border|estimator|k|sdq``."""
    return {key(c): result(c) for c in cases()}


TOL = 1e-12


def _same(got, want) -> bool:
    if want is None or isinstance(want, str):
        return got is None if want is None else math.isnan(got) if want == "nan" else got == float(want)
    if isinstance(want, list):
        return got is not None and len(got) == len(want) and all(_same(g, w) for g, w in zip(got, want))
    if isinstance(want, int):
        return got == want
    return got is not None and abs(got - want) <= TOL * abs(want)


@pytest.mark.parametrize("case", list(cases()), ids=key)
def test_results_unchanged(case):
    got, want = result(case), json.loads(RECORD.read_text())[key(case)]
    bad = {k: (got[k], w) for k, w in want.items() if k != "n0" and not _same(got[k], w)}
    # n0 is a unit vector: its components to 1e-12 of its length (a near-zero component has no relative digits)
    assert max(abs(g - w) for g, w in zip(got["n0"], want["n0"])) <= TOL
    assert not bad, bad


def test_record_covers_every_case():
    assert sorted(json.loads(RECORD.read_text())) == sorted(key(c) for c in cases())


def _clean(v):
    if isinstance(v, float) and not math.isfinite(v):
        return repr(v)
    return v


if __name__ == "__main__":
    data = {k: {kk: ([_clean(x) for x in vv] if isinstance(vv, list) else _clean(vv)) for kk, vv in row.items()}
            for k, row in results().items()}
    RECORD.write_text(json.dumps(data, indent=0, sort_keys=True) + "\n")
    print(len(data), "cases", RECORD)
