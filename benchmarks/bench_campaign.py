"""Campaigns (`urushi batch`, issue 20): the demo's campaign with 1 and 2 local jobs and on a local
two-worker Dask cluster, and a 100-sample campaign of tiny scans for the cost of a step itself.

Every step is a new `python -m urushi` process, so a step costs at least one interpreter start
with numpy and scipy imported; the 100-sample row measures that floor against a bare
`python -c "import numpy, scipy"` start in the same run.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _batch(campaign: Path, out: Path, *extra: str) -> tuple[float, dict]:
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "urushi", "batch", str(campaign), "-o", str(out), "--json", *extra],
                          capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-2000:])
    return seconds, json.loads(proc.stdout)


def _cluster(folder: Path, n_workers: int) -> tuple[str, list[subprocess.Popen]]:
    dask = str(Path(sys.executable).parent / "dask")
    file = folder / "scheduler.json"
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(file)], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)]
    while not file.exists():
        time.sleep(0.1)
    procs += [subprocess.Popen([dask, "worker", "--scheduler-file", str(file), "--nthreads", "1", "--no-dashboard"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
              for _ in range(n_workers)]
    time.sleep(3.0)  # let the workers register
    return json.loads(file.read_text())["address"], procs


def _tiny_campaign(folder: Path, n: int) -> Path:
    lines = ['[defaults.roughness]', 'pitch_um = 2.0', 'height_unit = "um"', 'normals = "gradient"', '']
    rng = np.random.default_rng(0)
    for k in range(n):
        np.save(folder / f"s{k}.npy", rng.normal(0, 0.05, (32, 32)))
        lines += ['[[sample]]', f'name = "s{k}"', f'scans = ["s{k}.npy"]', '']
    path = folder / "campaign.toml"
    path.write_text("\n".join(lines))
    return path


def run(plot_dir: Path, repeats: int) -> str:
    from urushi.core.demo import pipeline

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        demo = pipeline.run_measurements(tmp / "demo", quick=True)
        rows = []
        for label, extra in (("local --jobs 1", ("--jobs", "1")), ("local --jobs 2", ("--jobs", "2"))):
            seconds, res = _batch(demo.campaign_file, tmp / label.replace(" ", "_"), *extra)
            rows.append((label, res["n_steps"], seconds))
        address, procs = _cluster(tmp, 2)
        try:
            seconds, res = _batch(demo.campaign_file, tmp / "dask", "--scheduler", address)
            rows.append(("Dask, 2 local workers", res["n_steps"], seconds))
        finally:
            for p in procs:
                os.killpg(p.pid, signal.SIGKILL)
        rerun, _ = _batch(demo.campaign_file, tmp / "local_--jobs_2", "--jobs", "2")
        rows.append(("rerun, nothing changed", 0, rerun))
        tiny = _tiny_campaign(tmp, 100)
        t100, res = _batch(tiny, tmp / "tiny", "--jobs", "2")
        t0 = time.perf_counter()
        for _ in range(5):
            subprocess.run([sys.executable, "-c", "import numpy, scipy.ndimage"], check=True)
        start = (time.perf_counter() - t0) / 5
    table = "\n".join(f"| {label} | {n} | {s:.1f} |" for label, n, s in rows)
    per_step = t100 / res["n_steps"]
    return f"""## Campaigns (`urushi batch`)

The quick demo's campaign (4 flat samples: 4 roughness, 4 merge, 4 fit-flat steps), each step its
own `python -m urushi` process:

| run | steps run | wall time (s) |
|---|---|---|
{table}

100 samples of one 32² scan each (`--jobs 2`): {t100:.1f} s for {res['n_steps']} steps, {per_step:.2f} s of wall time per
step with two at a time, so {per_step * 2:.2f} s per step process, against {start:.2f} s for a bare
`python -c "import numpy, scipy.ndimage"` (the floor of any step that is a new process); the other
{max(per_step * 2 - start, 0.0):.2f} s are Urushi's import and CLI, the 32² roughness itself and the campaign's bookkeeping.
"""
