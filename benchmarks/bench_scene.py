"""``urushi scene`` on a scanner-sized mesh: against Blender's own import of the same OBJ (issue 17).

The bench writes a 1 M-face OBJ (a sake cup of 1.02 M triangles, 41 MB, no normals, so the winding is
made consistent as for a raw scan) and measures, each in a fresh process, interleaved over the
repeats:

* **floor**: ``import bpy`` + ``bpy.ops.wm.obj_import`` of the file (Blender reading it, nothing more);
* **scene**: ``python -m urushi scene --preset sake-cup --mesh cup.obj -o out.blend`` (Blender's import,
  the checks that it read the file as the core reader would, the winding, the simulation plan with its
  ray queries, the scene, the .blend), its wall time and peak RSS;
* **start-up**: ``python -m urushi version`` (the command line's own start: parser, imports);
* **stages** inside one process after ``import bpy``: the importer alone, ``addon.meshes.import_mesh``
  (and, again, its byte scan and winding alone),
  the plan through ``mathutils.bvhtree`` and through the NumPy BVH, 1024 rays on each BVH and 16 rays
  by brute force (the pre-issue-17 method, 1024 extrapolated).

Needs bpy (a note otherwise).
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: The sake cup's profile and revolution resolution: 2 · 200 · 1250 + caps = 1.02 M triangles.
N_PROFILE, N_AROUND = 200, 1250

_FLOOR = """
import sys, time
t0 = time.perf_counter()
import bpy
t1 = time.perf_counter()
bpy.ops.wm.obj_import(filepath=sys.argv[1], forward_axis='Y', up_axis='Z')
t2 = time.perf_counter()
print("BENCH", t1 - t0, t2 - t1, file=sys.stderr)
"""

_STAGES = """
import json, sys, time
import numpy as np
import bpy
from urushi.addon import meshes, render, scenes
from urushi.core.capture import mesh_obj, mesh_orient, raycast, simulation_plan as sp
from urushi.core.capture.description import preset

path, out = sys.argv[1], {}
def clock(name, fn):
    t = time.perf_counter(); value = fn(); out[name] = time.perf_counter() - t; return value
bpy.ops.wm.read_factory_settings(use_empty=True)
with render.quiet_output():
    clock("obj_import", lambda: bpy.ops.wm.obj_import(filepath=path, forward_axis='Y', up_axis='Z'))
scene = scenes.fresh_capture_file()
obj, mesh = clock("import_mesh", lambda: meshes.import_mesh(path))
clock("byte_scan_in_import_mesh", lambda: mesh_obj.scan(path))
clock("winding_in_import_mesh", lambda: mesh_orient.orient(mesh.vertices, mesh.faces))
cap = preset("sake-cup")
clock("plan_blender_bvh", lambda: sp.make_plan(cap, mesh, caster=meshes.caster_for(obj, mesh)))
clock("plan_numpy_bvh", lambda: sp.make_plan(cap, mesh))
rng = np.random.default_rng(0)
faces = rng.choice(mesh.n_faces, 1024)
o, d = mesh.triangles()[faces].mean(axis=1), rng.normal(size=(1024, 3))
bvh = clock("numpy_bvh_build", lambda: raycast.NumpyBVH(mesh))
a = clock("numpy_bvh_1024_rays", lambda: bvh.cast(o, d, skip_faces=faces, t_min=1e-12))
blender = meshes.caster_for(obj, mesh)
b = clock("blender_bvh_build_and_1024_rays", lambda: blender.cast(o, d, skip_faces=faces, t_min=1e-12))
c = clock("brute_force_16_rays", lambda: raycast.BruteForce(mesh).cast(o[:16], d[:16], skip_faces=faces[:16], t_min=1e-12))
out["agree_numpy_blender"] = float(np.mean(a.hit == b.hit))
out["agree_numpy_brute"] = float(np.mean(a.face[:16] == c.face))
out["faces"] = mesh.n_faces
print("BENCH", json.dumps(out), file=sys.stderr)
"""


def _child(argv: list[str], env: dict) -> tuple[float, float, str]:
    """(wall s, peak RSS GiB, stderr) of one child process (its own rusage, from ``os.wait4``)."""
    with tempfile.TemporaryFile("w+") as err:
        t = time.perf_counter()
        proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=err, text=True, env=env)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t
        proc.returncode = os.waitstatus_to_exitcode(status)
        err.seek(0)
        text = err.read()
    if proc.returncode:
        raise RuntimeError(f"{argv[:4]} failed: {text[-2000:]}")
    return wall, usage.ru_maxrss / 2 ** 20, text


def _bench_line(err: str) -> str:
    return next(line for line in err.splitlines() if line.startswith("BENCH ")).split(" ", 1)[1]


def run(plot_dir: Path, repeats: int) -> str:
    try:
        import bpy  # noqa: F401
    except ImportError:
        return "## Meshes (`bench_scene`)\n\nNot run: no bpy in this Python.\n"
    from urushi.core.capture import mesh_io
    from urushi.core.synthetic import shapes

    env = {k: v for k, v in os.environ.items() if k != "OCIO"}
    with tempfile.TemporaryDirectory() as tmp:
        obj = Path(tmp) / "cup.obj"
        cup = shapes.sake_cup(n_profile=N_PROFILE, n_around=N_AROUND)
        mesh_io.write_obj(cup, obj)
        size_mb = obj.stat().st_size / 1e6
        floor_import, floor_bpy, scene_wall, scene_rss, floor_rss, start = [], [], [], [], [], []
        for k in range(repeats):  # interleaved: the machine's load falls on both alike
            _, rss, err = _child([sys.executable, "-c", _FLOOR, str(obj)], env)
            floor_rss.append(rss)
            t_bpy, t_import = map(float, _bench_line(err).split())
            floor_bpy.append(t_bpy)
            floor_import.append(t_import)
            wall, rss, err = _child([sys.executable, "-m", "urushi", "scene", "--preset", "sake-cup", "--mesh",
                                     str(obj), "-o", str(Path(tmp) / f"out{k}.blend")], env)
            scene_wall.append(wall)
            scene_rss.append(rss)
            start.append(_child([sys.executable, "-m", "urushi", "version"], env)[0])
        _, _, err = _child([sys.executable, "-c", _STAGES, str(obj)], env)
        stages = json.loads(_bench_line(err))
    med = statistics.median
    floor = med(floor_bpy) + med(floor_import)
    ratio = med(scene_wall) / floor
    after_bpy = med(scene_wall) - med(floor_bpy)
    rows = "\n".join(f"| {name.replace('_', ' ')} | {value:.2f} |" for name, value in stages.items()
                     if name not in ("faces", "agree_numpy_blender", "agree_numpy_brute"))
    brute_1024 = stages["brute_force_16_rays"] * 64
    return f"""## Meshes (`bench_scene`)

`scene` on a scanner-sized OBJ ({stages['faces']:,} triangles, {size_mb:.0f} MB, no normals), each run a fresh
process, medians of {repeats} interleaved rounds:

| command | wall time (s) |
|---|---|
| floor: `import bpy` + `bpy.ops.wm.obj_import` | {floor:.2f} (bpy {med(floor_bpy):.2f} + import {med(floor_import):.2f}) |
| `urushi scene --preset sake-cup --mesh cup.obj -o out.blend` | {med(scene_wall):.2f} |
| ratio scene / floor | **{ratio:.2f}×** (target ≤ 3×); after `import bpy`: {after_bpy:.2f} s = {after_bpy / med(floor_import):.2f}× the importer |
| start-up: `python -m urushi version` | {med(start):.2f} |

Peak RSS: scene {max(scene_rss):.2f} GiB, floor {max(floor_rss):.2f} GiB (the memory limit, 2 GiB by default, is
checked before the import: 160 B/vertex + 480 B/face estimated).

Stages in one process after `import bpy` (one run):

| stage | time (s) |
|---|---|
{rows}

1024 rays by brute force (extrapolated from 16): {brute_1024:.0f} s; the NumPy BVH answers the same rays as
Blender's BVH for {100 * stages['agree_numpy_blender']:.1f} % of them and as brute force for
{100 * stages['agree_numpy_brute']:.0f} % of the 16.

Where the time beyond Blender's import goes: inside `import mesh`, the byte scan that decides whether Blender reads
the file as the core reader would (`core/capture/mesh_obj.scan`; `scene` surveys the file once, before it replaces
the open file, and hands the survey to the import) and the consistent winding of a file without normals
(`mesh_orient`), both in the stage rows above, then reading Blender's arrays back; the plan (candidate faces on a
65k-face subset, Blender's BVH from the object, 1024 rays); outside them `import bpy`, the command's start (only
the `scene` module is imported, but its options import the capture presets and with them SciPy) and writing the
1 M-face .blend.
"""
