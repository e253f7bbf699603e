"""Peers of the height-map and HDR stages (issue 17), run beside Urushi where installed.

The peers are bench-only (``pip install -r requirements/bench.txt -c requirements/pins.txt``;
Open3D also needs the system's ``libusb-1.0-0``); none is a dependency of Urushi. A peer that does not import is reported as such
in the bench output, with the reason, instead of a time. Mitsuba 3 (the curved fit's peer) is
installable from the same file; its row belongs to ``bench_curved``.
"""

from __future__ import annotations

import importlib
import time
from typing import Callable, Optional, Sequence

import numpy as np

#: Import name → distribution name, for the report.
PEERS = {"open3d": "open3d", "colour_hdri": "colour-hdri", "HDRutils": "HDRutils", "mitsuba": "mitsuba"}


def status(module: str) -> tuple[Optional[object], str]:
    """(the module or None, ``"name version"`` or why it is missing)."""
    try:
        mod = importlib.import_module(module)
    except Exception as exc:  # an ImportError, or a missing system library behind one
        return None, f"{PEERS[module]} not available here ({type(exc).__name__}: {str(exc)[:80]}); " \
                     "pip install -r requirements/bench.txt -c requirements/pins.txt"
    from importlib.metadata import version

    return mod, f"{PEERS[module]} {version(PEERS[module])}"


def open3d_normals(z: np.ndarray, pitch: tuple[float, float], k: int = 6) -> tuple[float, np.ndarray]:
    """Seconds and unit normals (ny, nx, 3), +z oriented, of Open3D's KNN normal estimation on the grid's points."""
    o3d, _ = status("open3d")
    ny, nx = z.shape
    yy, xx = np.mgrid[0:ny, 0:nx]
    pts = np.stack([xx.ravel() * pitch[0], yy.ravel() * pitch[1], z.ravel()], axis=1)
    t0 = time.perf_counter()
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(knn=k))
    normals = np.asarray(cloud.normals)
    seconds = time.perf_counter() - t0
    normals = np.where(normals[:, 2:3] < 0, -normals, normals)
    return seconds, normals.reshape(ny, nx, 3)


def _linear_half_res(path: str) -> np.ndarray:
    """A DNG as linear camera RGB at half resolution, 0 … 1 (what a peer that reads raw files gets)."""
    import rawpy

    with rawpy.imread(path) as raw:
        rgb = raw.postprocess(gamma=(1, 1), no_auto_bright=True, output_bps=16, half_size=True,
                              user_wb=[1.0, 1.0, 1.0, 1.0], output_color=rawpy.ColorSpace.raw, user_flip=0)
    return rgb.astype(np.float64) / 65535.0


def colour_hdri_merge(paths: Sequence[str], times: Sequence[float]) -> tuple[float, np.ndarray]:
    """Seconds and radiance of colour-hdri's ``image_stack_to_HDRI`` (Debevec weights), raw files read by rawpy."""
    ch, _ = status("colour_hdri")
    t0 = time.perf_counter()
    stack = ch.ImageStack()
    for path, t in zip(paths, times):
        stack.append(ch.Image(path, _linear_half_res(path), ch.Metadata(f_number=8.0, exposure_time=float(t), iso=100)))
    hdr = ch.image_stack_to_HDRI(stack)
    return time.perf_counter() - t0, hdr


def hdrutils_merge(paths: Sequence[str], times: Sequence[float]) -> tuple[float, np.ndarray]:
    """Seconds and radiance of HDRutils' ``merge`` (raw files, its default solver), exposures given."""
    hu, _ = status("HDRutils")
    t0 = time.perf_counter()
    hdr = hu.merge(list(paths), demosaic_first=False, exp=np.asarray(times, dtype=np.float64),
                   gain=np.ones(len(paths)), aperture=np.full(len(paths), 8.0), color_space="raw")
    out = hdr[0] if isinstance(hdr, tuple) else hdr
    return time.perf_counter() - t0, np.asarray(out)


def scaled_difference(peer: np.ndarray, reference: np.ndarray) -> float:
    """Median |peer·s / reference − 1| with the one scale s that peers leave free (their units differ)."""
    a, b = np.asarray(peer, dtype=np.float64), np.asarray(reference, dtype=np.float64)
    if a.shape[0] == 2 * b.shape[0] and a.shape[1] == 2 * b.shape[1]:  # a full-resolution peer: 2 × 2 means
        a = a.reshape(b.shape[0], 2, b.shape[1], 2, *a.shape[2:]).mean(axis=(1, 3))
    if a.shape != b.shape:
        raise ValueError(f"peer image {a.shape} and reference {b.shape} do not match")
    ok = np.isfinite(a) & np.isfinite(b) & (a > 0) & (b > 0)
    if not ok.any():
        return float("nan")
    s = float(np.median(b[ok] / a[ok]))
    return float(np.median(np.abs(a[ok] * s / b[ok] - 1.0)))


def timed_or_reason(module: str, fn: Callable, *args) -> tuple[Optional[float], object, str]:
    """(seconds or None, result or None, label): the peer's run, or why it did not run."""
    mod, label = status(module)
    if mod is None:
        return None, None, label
    try:
        seconds, result = fn(*args)
    except Exception as exc:  # a peer's own failure on this input is reported, not fatal to the bench
        return None, None, f"{label}: failed ({type(exc).__name__}: {str(exc)[:80]})"
    return seconds, result, label
