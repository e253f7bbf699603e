"""``urushi batch`` (issue 20): the campaign file, exact agreement with the demo, resume after a
kill, a failing step, and a real Dask cluster (scheduler and two workers started here) that
loses a worker mid-run."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from urushi.core.campaign.spec import load_campaign
from urushi.core.demo import pipeline
from urushi.core.demo.campaign import write_campaign
from urushi.core.util.errors import UrushiInputError


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory):
    """The quick demo's measurements (4 flat samples) and its campaign.toml."""
    return pipeline.run_measurements(tmp_path_factory.mktemp("demo"), quick=True)


def _small(demo, folder: Path, n: int = 2) -> Path:
    """A campaign of the demo's first ``n`` samples, written in ``folder``."""
    part = dataclasses.replace(demo, samples=demo.samples[:n])
    return write_campaign(part, pipeline.CAMPAIGN_ROUGHNESS,
                          {"deg_per_px": demo.cfg.deg_per_px, "distance_mm": demo.cfg.distance_m * 1000.0,
                           **pipeline.CAMPAIGN_FIT}, path=folder / "campaign.toml")


def _batch(*argv: object, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "urushi", "batch", *map(str, argv), "--json"],
                          capture_output=True, text=True, timeout=timeout)


def _values(library: Path) -> dict[str, tuple]:
    return {s["name"]: (s["R"], s["m"]) for s in json.loads(library.read_text())["samples"]}


def _rows(out: Path) -> list[dict]:
    return json.loads((out / "batch.json").read_text())["steps"]


def test_every_mistake_of_a_campaign_file_is_named_with_its_line(tmp_path: Path) -> None:
    (tmp_path / "scan.x3p").write_bytes(b"")
    bad = tmp_path / "c.toml"
    bad.write_text('[campaign]\nname = "x"\n\n[defaults.rougness]\nk = 6\n\n'
                   '[[sample]]\nname = "A"\nscans = ["missing_*.x3p"]\ncolour = "red"\n\n'
                   '[[sample]]\nname = "A"\nscans = ["scan.x3p"]\nior = 0.5\n[sample.fit_flat]\noffset = [true]\n')
    with pytest.raises(UrushiInputError) as info:
        load_campaign(bad)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{bad}: 6 mistakes:")
    for part in ("unknown step [rougness]", "line 9: sample 'A': scans: 'missing_*.x3p' matches no file",
                 "line 10: sample 'A': unknown key 'colour'", "line 15: sample 'A': ior = 0.5",
                 "line 17: sample 'A': [fit_flat] offset: a list of true/false",
                 "line 12: sample name 'A' is used twice (also line 7)"):
        assert part in msg, part
    (tmp_path / "t.toml").write_text("[campaign\n")
    with pytest.raises(UrushiInputError, match=r"not valid TOML.*line 1"):
        load_campaign(tmp_path / "t.toml")


def test_batch_reproduces_the_demo_exactly_and_a_rerun_does_nothing(demo, tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = _batch(demo.campaign_file, "-o", out, "--jobs", "2")
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert (result["done"], result["failed"], result["reused"]) == (12, 0, 0)
    # Same files, same options, one process per step: the demo's R and m to the last bit.
    assert _values(out / "library.json") == _values(demo.library_file)
    # Each sample keeps its scan's anisotropic R with R's settings, as Measure Roughness does (issue 19).
    scans = {r["R"]: r for r in (json.loads(p.read_text()) for p in (out / "samples").rglob("roughness/*.json"))}
    for sample in json.loads((out / "library.json").read_text())["samples"]:  # one scan each: the scan's R
        scan = scans[sample["R"]]
        assert (sample["R_settings"]["R_u"], sample["R_settings"]["R_v"]) == (scan["R_u"], scan["R_v"])
    cal, ours = json.loads(demo.calibration_file.read_text()), json.loads((out / "calibration.json").read_text())
    assert (ours["c0"], ours["c1"]) == (cal["c0"], cal["c1"])
    assert "lacquer C" in (out / "report.html").read_text()
    results = {p: p.stat().st_mtime_ns for p in (out / "samples").rglob("*.json")}
    again = _batch(demo.campaign_file, "-o", out, "--jobs", "2")
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["reused"] == 12
    assert {p: p.stat().st_mtime_ns for p in (out / "samples").rglob("*.json")} == results


def test_a_failing_step_stops_nothing_else_and_is_kept_until_retried(demo, tmp_path: Path) -> None:
    campaign = _small(demo, tmp_path)
    broken = tmp_path / "broken.x3p"
    broken.write_bytes(b"PK\x03\x04 not an x3p")
    text = campaign.read_text()
    first_scan = text.split('scans = ["', 1)[1].split('"', 1)[0]
    campaign.write_text(text.replace(first_scan, "broken.x3p", 1))
    out = tmp_path / "out"
    proc = _batch(campaign, "-o", out, "--jobs", "2")
    assert proc.returncode == 2
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("urushi: error:")]
    assert len(errors) == 1 and "1 of 6 steps failed" in errors[0]
    rows = {r["id"]: r for r in _rows(out)}
    failed = [r for r in rows.values() if r["status"] == "failed"]
    assert len(failed) == 1 and failed[0]["kind"] == "roughness" and "broken.x3p" in failed[0]["error"]
    assert sum(r["status"] == "done" for r in rows.values()) == 5
    library = json.loads((out / "library.json").read_text())["samples"]
    assert [s["R"] is None for s in library] == [True, False]  # the sample keeps its m
    kept = json.loads(_batch(campaign, "-o", out).stdout)
    assert (kept["reused"], kept["failed"]) == (6, 1)
    retried = json.loads(_batch(campaign, "-o", out, "--retry-failed").stdout)
    assert (retried["reused"], retried["failed"]) == (5, 1)


def test_a_killed_run_resumes_where_it_stopped(demo, tmp_path: Path) -> None:
    campaign, out = _small(demo, tmp_path), tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "urushi", "batch", str(campaign), "-o", str(out), "--jobs", "1"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and proc.poll() is None:
            if (out / "batch.json").exists() and sum(r["status"] == "done" for r in _rows(out)) >= 2:
                break
            time.sleep(0.2)
        assert proc.poll() is None, "the campaign ended before it could be killed"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    done_before = sum(r["status"] == "done" for r in _rows(out))
    resumed = _batch(campaign, "-o", out, "--jobs", "2")
    assert resumed.returncode == 0, resumed.stderr
    result = json.loads(resumed.stdout)
    assert result["done"] == 6 and result["reused"] >= done_before >= 2
    expected = {k: v for k, v in _values(demo.library_file).items() if k in _values(out / "library.json")}
    assert _values(out / "library.json") == expected and len(expected) == 2


def _start(*argv: object, log: Path) -> subprocess.Popen:
    return subprocess.Popen([str(Path(sys.executable).parent / "dask"), *map(str, argv)], stdout=open(log, "w"),
                            stderr=subprocess.STDOUT, start_new_session=True)


def test_a_dask_cluster_that_loses_a_worker_still_completes_the_campaign(demo, tmp_path: Path) -> None:
    campaign, out = _small(demo, tmp_path), tmp_path / "out"
    file = tmp_path / "scheduler.json"
    procs = [_start("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                    "--scheduler-file", file, log=tmp_path / "scheduler.log")]
    try:
        deadline = time.monotonic() + 120
        while not file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(file.read_text())["address"]
        workers = [_start("worker", "--scheduler-file", file, "--nthreads", "1", "--no-dashboard",
                          "--name", f"w{k}", log=tmp_path / f"worker{k}.log") for k in range(2)]
        procs += workers
        run = subprocess.Popen([sys.executable, "-m", "urushi", "batch", str(campaign), "-o", str(out),
                                "--scheduler", address, "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
        while run.poll() is None and not ((out / "batch.json").exists()
                                          and any(r["status"] == "done" for r in _rows(out))):
            time.sleep(0.1)
        os.killpg(workers[0].pid, signal.SIGKILL)  # a worker dies while steps are in flight
        stdout, stderr = run.communicate(timeout=600)
        assert run.returncode == 0, stderr
        result = json.loads(stdout)
        assert (result["done"], result["failed"]) == (6, 0)
        rows = _rows(out)
        assert len(rows) == len({r["id"] for r in rows}) == 6  # every step once, none twice
        expected = {k: v for k, v in _values(demo.library_file).items() if k in _values(out / "library.json")}
        assert _values(out / "library.json") == expected and len(expected) == 2
    finally:
        for p in procs:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait()
