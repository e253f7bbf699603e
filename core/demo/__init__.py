"""``urushi demo``: the whole pipeline on generated, SYNTHETIC sample data (docs/demo.md).

    from urushi.core import demo
    run = demo.run("out/demo", quick=False, progress=print_progress, blender=blender_step)

Steps (progress ``step k/5``): 1 laser height maps → R, 2 RAW brackets → HDR → m,
3 R–m calibration (:mod:`.pipeline`), 4 the Blender step (``blender(run)``, supplied by
:mod:`urushi.addon.demo`; skipped when None), 5 report (:mod:`.report`). Modules:
:mod:`.samples` (what is generated, the truth), :mod:`.data` (generators writing x3p and
DNG files), :mod:`.plots`.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Optional

from ..util.progress import ProgressCallback
from .pipeline import STEPS, DemoRun, SampleRun, run_measurements
from .report import write_report

__all__ = ["STEPS", "DemoRun", "SampleRun", "run", "run_measurements", "write_report"]


def run(out: str | Path, *, quick: bool = False, progress: Optional[ProgressCallback] = None,
        blender: Optional[Callable[[DemoRun], None]] = None) -> DemoRun:
    """Run all steps into ``out``; ``blender(run)`` does step 4 (None: recorded as skipped)."""
    started = time.perf_counter()
    demo = run_measurements(Path(out), quick, progress)
    demo.clock.start(4)
    if blender is None:
        demo.clock.done("skipped (no Blender in this Python)")
    else:
        blender(demo)
        demo.clock.done(demo.blender.get("summary", ""))
    demo.clock.start(5)
    files = write_report(demo, started)
    demo.clock.done(f"wrote {files['report']} and {len(files) - 1} other files")
    return demo
