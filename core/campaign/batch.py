"""``run_campaign``: a campaign file → its steps run → library, calibration, report, batch.json."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from ..calibration import library
from ..util.errors import UrushiInputError
from ..util.progress import ProgressCallback
from ..util.results import ResultMixin
from . import assemble
from .run import DaskExecutor, LocalExecutor, Scheduler, load_state
from .spec import CampaignSpec, load_campaign
from .steps import campaign_steps

#: Files a campaign writes at the top of its output folder (samples/ holds the rest).
TOP_OUTPUTS = ("batch.json", "library.json", "calibration.json", "calibration.png", "report.html")


@dataclass(frozen=True)
class BatchResult(ResultMixin):
    """What ``urushi batch`` did (``--json``)."""

    campaign: str
    out: str
    n_samples: int
    n_steps: int
    done: int
    failed: int
    blocked: int
    reused: int                         #: steps skipped because their key and outputs were unchanged
    library: Optional[str]
    calibration: Optional[str]
    calibration_source: str
    report: str
    failures: tuple[tuple[str, str], ...]   #: (step id, error line)
    warnings: tuple[str, ...]


def _check_out(out: Path, spec: CampaignSpec) -> None:
    """The output folder: new, or an earlier run of the same campaign; never holds an input."""
    if out.exists() and not out.is_dir():
        raise UrushiInputError(f"-o {out}: a file of that name exists; give a folder for the campaign's outputs")
    if out.is_dir() and any(out.iterdir()) and not (out / "batch.json").exists():
        raise UrushiInputError(f"-o {out}: the folder has other files and no batch.json; give a new or empty "
                               "folder (or the folder of an earlier run of this campaign, to resume it)")
    inputs = {spec.path, *(p for s in spec.samples for p in (*s.scans, *s.bracket, *s.white))}
    owned = {(out / name).resolve() for name in TOP_OUTPUTS}
    samples_dir = (out / "samples").resolve()
    for p in inputs:
        if p in owned or samples_dir in p.parents:
            raise UrushiInputError(f"{p} is an input of the campaign and would be written by it: choose another -o")


def run_campaign(path: str | os.PathLike, out: str | os.PathLike, *, jobs: Optional[int] = None,
                 scheduler: Optional[str] = None, retry_failed: bool = False,
                 progress: Optional[ProgressCallback] = None) -> BatchResult:
    """Run every step of a campaign file that is not already done, then assemble the outputs.

    Parameters
    ----------
    path
        The campaign TOML file (docs/campaign.md).
    out
        Output folder: created, or an earlier run's folder, which is resumed.
    jobs
        Steps at a time on this machine (default: the number of cores); each step is its own
        process and gets 1/jobs of the memory limit.
    scheduler
        ``tcp://HOST:PORT`` of a Dask ``distributed`` scheduler: run the steps on its workers
        instead (they need the same Urushi and the files at the same paths).
    retry_failed
        Run again the steps that failed before with unchanged inputs (default: keep their error).
    """
    spec = load_campaign(path)
    out = Path(out).resolve()
    _check_out(out, spec)
    if jobs is not None and not 1 <= jobs <= 256:
        raise UrushiInputError(f"--jobs {jobs}: give 1 … 256 steps at a time")
    steps = campaign_steps(spec, out)
    earlier = load_state(out / "batch.json")
    out.mkdir(parents=True, exist_ok=True)
    executor = DaskExecutor(scheduler) if scheduler else LocalExecutor(jobs or os.cpu_count() or 1)
    sched = Scheduler(steps, executor, earlier, lambda st: assemble.save_state(out / "batch.json", spec, st),
                      retry_failed=retry_failed, progress=progress)
    try:
        states = sched.run()
    except BaseException:  # Ctrl-C: what finished is in batch.json; steps in flight are lost
        executor.close(cancel=True)
        assemble.save_state(out / "batch.json", spec, sched.states)
        raise
    executor.close()
    lib = assemble.build_library(spec, steps, states)
    lib_path = library.save(lib, out / "library.json") if lib.samples else None
    cal, cal_note = assemble.campaign_calibration(spec, lib)
    cal_path = cal.save(out / "calibration.json") if cal is not None else None
    report = assemble.write_report(out, spec, lib, cal, cal_note, states)
    rows = list(states.values())
    return BatchResult(
        campaign=str(spec.path), out=str(out), n_samples=len(spec.samples), n_steps=len(rows),
        done=sum(r.status == "done" for r in rows), failed=sum(r.status == "failed" for r in rows),
        blocked=sum(r.status == "blocked" for r in rows), reused=sum(r.reused for r in rows),
        library=str(lib_path) if lib_path else None, calibration=str(cal_path) if cal_path else None,
        calibration_source=cal_note, report=str(report),
        failures=tuple((r.id, r.error) for r in rows if r.status == "failed"),
        warnings=tuple(f"{r.id}: {w}" for r in rows for w in r.warnings))


def campaign_table(path: str | os.PathLike, out: str | os.PathLike | None = None) -> list[dict[str, str]]:
    """The steps of a campaign file as rows (step id, sample, kind, status, error), with the
    statuses of an earlier run in ``out`` when there is one (else "pending"): what the Blender
    panel lists before and after a run."""
    spec = load_campaign(path)
    folder = Path(out).resolve() if out else spec.path.parent / "campaign-out"
    earlier = load_state(folder / "batch.json") if out else {}
    rows = []
    for step in campaign_steps(spec, folder):
        row = earlier.get(step.id, {})
        rows.append({"id": step.id, "sample": step.sample, "kind": step.kind,
                     "status": str(row.get("status", "pending")), "error": str(row.get("error", ""))})
    return rows
