"""Running a campaign's steps: local processes or a Dask cluster, resumable and idempotent.

Every step runs the ``urushi`` command line in its own process (:func:`execute`), on this
machine (``jobs`` at a time) or on the workers of a Dask ``distributed`` scheduler. Only this
process writes the campaign's state (``batch.json``, rewritten atomically after every step):
a worker that dies mid-step loses that step, which the scheduler runs again elsewhere, and the
command's own outputs are atomic, so nothing is half-written or recorded twice. A rerun skips
every step whose key (:func:`.steps.step_key`) and outputs are unchanged, and — unless
``retry_failed`` — every step that failed with the same key.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional

from ..util import limits
from ..util.atomic import write_text_atomic
from ..util.errors import UrushiInputError
from ..util.progress import ProgressCallback, report
from .steps import Step, step_key

STATE_FORMAT = "urushi-batch"
#: Statuses of a step in batch.json.
STATUSES = ("done", "failed", "blocked", "pending")


def launcher() -> list[str]:
    """The command that runs ``urushi`` here: ``python -m urushi``, or this Blender's ``-c urushi``."""
    bpy = sys.modules.get("bpy")
    if __package__.split(".")[0] == "urushi" or bpy is None:
        return [sys.executable, "-m", "urushi"]
    return [bpy.app.binary_path, "-q", "-b", "-c", "urushi"]  # the user's Blender, extension enabled


def execute(command: str, argv: list[str], env: dict[str, str]) -> dict[str, Any]:
    """Run ``urushi COMMAND ARGV --json`` in a new process; its exit status, JSON and error line.

    A plain function of files and strings, so that Dask workers can run it too (they import
    it as ``urushi.core.campaign.run.execute``).
    """
    t0 = time.perf_counter()
    proc = subprocess.run([*launcher(), command, *argv, "--json"], capture_output=True, text=True,
                          env={**os.environ, **env}, stdin=subprocess.DEVNULL)
    payload: Any = None
    try:
        payload = json.loads(proc.stdout) if proc.stdout.strip() else None
    except json.JSONDecodeError:
        payload = None
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    error = next((ln for ln in lines if ln.startswith("urushi: error:")), lines[-1] if lines else "")
    return {"returncode": proc.returncode, "result": payload, "error": error if proc.returncode else "",
            "seconds": time.perf_counter() - t0, "host": os.uname().nodename}


class LocalExecutor:
    """``jobs`` steps at a time, each in its own process, sharing the memory limit."""

    def __init__(self, jobs: int):
        self.jobs = jobs
        self._pool = ThreadPoolExecutor(max_workers=jobs, thread_name_prefix="urushi-batch")
        # Each step may use an equal share of the limit, so that `jobs` big steps fit at once.
        self.env = {"URUSHI_MAX_MEMORY_GIB": repr(limits.max_memory_bytes() / 2**30 / jobs)}

    def submit(self, step: Step, key: str) -> Future:
        return self._pool.submit(execute, step.command, list(step.argv), self.env)

    def wait_any(self, futures: list) -> set:
        return wait(futures, return_when=FIRST_COMPLETED)[0]

    def close(self, cancel: bool = False) -> None:
        self._pool.shutdown(wait=not cancel, cancel_futures=cancel)


class DaskExecutor:
    """The same steps on a Dask ``distributed`` cluster (workers need Urushi and the files)."""

    def __init__(self, address: str):
        try:
            from distributed import Client
        except ImportError:
            raise UrushiInputError("--scheduler needs the dask distributed package: "
                                   "pip install 'distributed' in the Python that runs urushi") from None
        try:
            self.client = Client(address, timeout="10s")
        except OSError as exc:
            raise UrushiInputError(f"--scheduler {address}: no Dask scheduler answers ({exc})") from None
        self.jobs = max(1, sum(self.client.nthreads().values()))
        self.env: dict[str, str] = {}

    def submit(self, step: Step, key: str) -> Future:
        # pure=False: a rerun of the same step is a new task; the key names it in the dashboard.
        return self.client.submit(execute, step.command, list(step.argv), self.env, pure=False,
                                  key=f"urushi-{step.id}-{key[:12]}-{time.monotonic_ns()}")

    def wait_any(self, futures: list) -> set:
        from distributed import wait as dask_wait

        return set(dask_wait(futures, return_when="FIRST_COMPLETED").done)

    def close(self, cancel: bool = False) -> None:
        self.client.close()


@dataclass
class StepState:
    """What is known of one step (a row of batch.json)."""

    id: str
    sample: str
    kind: str
    status: str = "pending"
    key: str = ""
    seconds: float = 0.0
    error: str = ""
    warnings: list[str] = field(default_factory=list)
    host: str = ""
    reused: bool = False


def load_state(path: Path) -> dict[str, dict]:
    """Rows of an earlier run's batch.json by step id (empty when there is none)."""
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UrushiInputError(f"{path}: an earlier run's state is damaged ({exc}); remove it to start "
                               "the campaign again") from None
    if not isinstance(data, dict) or data.get("format") != STATE_FORMAT:
        raise UrushiInputError(f"{path} is not an urushi batch.json: choose another -o folder")
    return {row["id"]: row for row in data.get("steps", []) if isinstance(row, dict) and "id" in row}


def _reusable(step: Step, key: str, row: dict | None, retry_failed: bool) -> Optional[str]:
    """The earlier status that stands for this step ("done"/"failed"), or None to run it."""
    if row is None or row.get("key") != key:
        return None
    if row.get("status") == "done" and step.result.exists() and all(p.exists() for p in step.writes):
        return "done"
    if row.get("status") == "failed" and not retry_failed:
        return "failed"
    return None


@dataclass
class Scheduler:
    """Runs steps in dependency order on an executor, recording each outcome as it comes."""

    steps: list[Step]
    executor: Any
    earlier: dict[str, dict]
    save: Callable[[dict[str, StepState]], None]
    retry_failed: bool = False
    progress: Optional[ProgressCallback] = None
    states: dict[str, StepState] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.states = {s.id: StepState(s.id, s.sample, s.kind) for s in self.steps}
        self.by_id = {s.id: s for s in self.steps}
        self.submitted: set[str] = set()
        self.t0 = time.perf_counter()

    def _ready(self) -> list[Step]:
        out = []
        for s in self.steps:
            st = self.states[s.id]
            if st.status != "pending" or s.id in self.submitted:
                continue
            deps = [self.states[d].status for d in s.after]
            if any(d in ("failed", "blocked") for d in deps):
                st.status, st.error = "blocked", f"not run: {', '.join(s.after)} did not succeed"
                continue
            if all(d == "done" for d in deps):
                out.append(s)
        return out

    def _finish(self, step: Step, outcome: dict) -> None:
        st = self.states[step.id]
        st.seconds, st.host = float(outcome["seconds"]), str(outcome.get("host", ""))
        result = outcome.get("result")
        if outcome["returncode"] == 0 and isinstance(result, dict):
            write_text_atomic(step.result, json.dumps(result, indent=1, sort_keys=True) + "\n")
            st.status, st.error = "done", ""
            st.warnings = [str(w) for w in result.get("warnings", []) or []]
        else:
            st.status = "failed"
            st.error = outcome.get("error") or f"exit status {outcome['returncode']}"

    def _report(self) -> None:
        counts = {k: sum(st.status == k for st in self.states.values()) for k in STATUSES}
        finished = counts["done"] + counts["failed"] + counts["blocked"]
        elapsed = time.perf_counter() - self.t0
        eta = elapsed / finished * (len(self.steps) - finished) if finished else float("nan")
        report(self.progress, finished / max(len(self.steps), 1),
               f"{counts['done']} done, {counts['failed']} failed, {counts['blocked']} blocked, "
               f"{counts['pending']} remaining" + (f", ETA {eta:.0f} s" if eta == eta and counts["pending"] else ""))

    def run(self) -> dict[str, StepState]:
        running: dict[Future, Step] = {}
        while True:
            for step in self._ready():
                st = self.states[step.id]
                upstream = {d: list(self.by_id[d].writes) for d in step.after}
                st.key = step_key(step, upstream)
                earlier = self.earlier.get(step.id)
                if (reused := _reusable(step, st.key, earlier, self.retry_failed)) is not None:
                    st.status, st.reused = reused, True
                    st.error = (earlier or {}).get("error", "")
                    st.warnings = list((earlier or {}).get("warnings", []))
                    st.seconds = float((earlier or {}).get("seconds", 0.0))
                    continue
                self.submitted.add(step.id)
                for p in (step.result, *step.writes):  # the commands write into existing folders only
                    p.parent.mkdir(parents=True, exist_ok=True)
                running[self.executor.submit(step, st.key)] = step
            if not running:
                if not self._ready():
                    break
                continue
            for fut in self.executor.wait_any(list(running)):
                step = running.pop(fut)
                try:
                    outcome = fut.result()
                except Exception as exc:  # a lost worker, a cancelled task: the step failed, the rest go on
                    outcome = {"returncode": -1, "error": f"{type(exc).__name__}: {exc}", "seconds": 0.0}
                self._finish(step, outcome)
            self.save(self.states)
            self._report()
        self.save(self.states)
        return self.states
