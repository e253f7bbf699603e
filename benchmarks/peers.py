"""Peers of the height-map and HDR stages (issue 17), run beside Urushi where installed.

The peers are bench-only (``pip install -r requirements/bench.txt -c requirements/pins.txt``;
Open3D also needs the system's ``libusb-1.0-0``); none is a dependency of Urushi. A peer that does not import is reported as such
in the bench output, with the reason, instead of a time. Mitsuba 3 (the curved fit's peer) is
installable from the same file; its row belongs to ``bench_curved``.

Every peer runs in a fresh interpreter (``python peers.py NAME IN OUT``): Open3D's TBB keeps ``bpy``
from importing later in the same process, and ``make bench`` runs ``bench_curved`` (bpy) after these.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

#: Import name → distribution name, for the report.
PEERS = {"open3d": "open3d", "colour_hdri": "colour-hdri", "HDRutils": "HDRutils", "mitsuba": "mitsuba"}


def status(module: str) -> tuple[bool, str]:
    """(importable, ``"name version"`` or why not), checked in a fresh interpreter."""
    done = subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True, text=True)
    if done.returncode != 0:
        reason = (done.stderr.strip().splitlines() or ["?"])[-1][:100]
        return False, f"{PEERS[module]} not available here ({reason}); " \
                      "pip install -r requirements/bench.txt -c requirements/pins.txt"
    from importlib.metadata import version

    return True, f"{PEERS[module]} {version(PEERS[module])}"


def open3d_normals(z: np.ndarray, pitch: tuple[float, float], k: int = 6) -> tuple[float, np.ndarray]:
    """Seconds and unit normals (ny, nx, 3), +z oriented, of Open3D's KNN normal estimation on the grid's points."""
    import open3d as o3d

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
    import colour_hdri as ch

    t0 = time.perf_counter()
    stack = ch.ImageStack()
    for path, t in zip(paths, times):
        stack.append(ch.Image(path, _linear_half_res(path), ch.Metadata(f_number=8.0, exposure_time=float(t), iso=100)))
    hdr = ch.image_stack_to_HDRI(stack)
    return time.perf_counter() - t0, hdr


def hdrutils_merge(paths: Sequence[str], times: Sequence[float]) -> tuple[float, np.ndarray]:
    """Seconds and radiance of HDRutils' ``merge`` (raw files, its default solver), exposures given."""
    import HDRutils as hu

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


#: The peers a fresh interpreter can run: name → (module, function).
RUNNERS = {"open3d_normals": ("open3d", open3d_normals), "colour_hdri_merge": ("colour_hdri", colour_hdri_merge),
           "hdrutils_merge": ("HDRutils", hdrutils_merge)}


def timed_or_reason(runner: str, *args) -> tuple[Optional[float], Optional[np.ndarray], str]:
    """(seconds or None, result or None, label): the peer's run in a fresh interpreter, or why it did not run.

    ``args`` are arrays, numbers and lists of paths, passed through a JSON/npz file.
    """
    module = RUNNERS[runner][0]
    ok, label = status(module)
    if not ok:
        return None, None, label
    with tempfile.TemporaryDirectory(prefix="urushi-peer-") as tmp:
        arrays = {f"a{i}": a for i, a in enumerate(args) if isinstance(a, np.ndarray)}
        plain = [None if isinstance(a, np.ndarray) else a for a in args]
        np.savez(Path(tmp) / "in.npz", **arrays, plain=np.array(json.dumps(plain)))
        done = subprocess.run([sys.executable, __file__, runner, tmp], capture_output=True, text=True)
        if done.returncode != 0:
            reason = (done.stderr.strip().splitlines() or ["?"])[-1][:100]
            return None, None, f"{label}: failed ({reason})"
        with np.load(Path(tmp) / "out.npz") as out:
            return float(out["seconds"]), out["result"], label


def _main(runner: str, folder: str) -> None:
    with np.load(Path(folder) / "in.npz") as data:
        plain = json.loads(str(data["plain"]))
        args = [data[f"a{i}"] if a is None else a for i, a in enumerate(plain)]
    seconds, result = RUNNERS[runner][1](*args)
    np.savez(Path(folder) / "out.npz", seconds=seconds, result=np.asarray(result, dtype=np.float64))


if __name__ == "__main__":
    _main(sys.argv[1], sys.argv[2])
