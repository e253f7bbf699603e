"""The job runner of long operators (addon/jobs.py, operators/_job.py), driven step by step as the
modal timer drives it: the work runs in a worker thread, Blender calls are served on the main
thread, progress is seen, a cancel stops the work at its next checkpoint, errors come back."""

from __future__ import annotations

import threading
import time

import pytest

import bpy  # noqa: E402  (required: tests/bpy fail loudly without it)

from urushi.addon import jobs  # noqa: E402
from urushi.core.util.errors import UrushiInputError  # noqa: E402
from urushi.core.util.progress import Cancelled  # noqa: E402

TIMEOUT_S = 30.0


def drive(runner: jobs.JobRunner, on_step=None) -> int:
    """Call step() as the modal timer does until the job ends; return the number of steps."""
    steps, t0 = 0, time.monotonic()
    while runner.step():
        assert time.monotonic() - t0 < TIMEOUT_S, "the job never ended"
        steps += 1
        if on_step is not None:
            on_step(steps)
        time.sleep(0.002)
    return steps


def test_job_serves_blender_calls_on_the_main_thread_and_reports_progress(empty_scene) -> None:
    seen: list[tuple[float, str]] = []

    def work(progress, on_main):
        assert threading.current_thread() is not threading.main_thread()
        names = []
        for i in range(3):
            progress(i / 3, f"material {i}")
            # Blender's data only from the main thread: the runner's step() makes the material.
            names.append(on_main(lambda i=i: (threading.current_thread() is threading.main_thread(),
                                              bpy.data.materials.new(f"job {i}").name)))
        return names

    runner = jobs.JobRunner(work)
    runner.start()
    drive(runner, lambda _: seen.append((runner.fraction, runner.message)))
    result = runner.outcome()
    assert [main for main, _ in result] == [True, True, True]
    assert sorted(m.name for m in bpy.data.materials if m.name.startswith("job ")) == ["job 0", "job 1", "job 2"]
    assert any(message.startswith("material") for _, message in seen)
    assert all(0.0 <= f <= 1.0 for f, _ in seen)


def test_cancel_stops_the_work_at_its_next_progress_report() -> None:
    done = []

    def work(progress, on_main):
        for i in range(100_000):
            progress(i / 100_000, "counting")
            time.sleep(0.001)
            done.append(i)
        return "finished"

    runner = jobs.JobRunner(work)
    runner.start()
    drive(runner, lambda steps: runner.cancel() if steps == 5 else None)
    assert runner.cancelled
    with pytest.raises(Cancelled):
        runner.outcome()
    assert 0 < len(done) < 100_000


def test_cancel_while_the_worker_waits_for_the_main_thread() -> None:
    """A Blender call still queued when Esc comes is answered with Cancelled, not run."""
    ran = []

    def work(progress, on_main):
        on_main(lambda: ran.append(1))
        return on_main(lambda: ran.append(2))

    runner = jobs.JobRunner(work)
    runner.start()
    runner.step()
    runner.cancel()
    drive(runner)
    with pytest.raises(Cancelled):
        runner.outcome()
    assert 2 not in ran


def test_errors_of_the_work_and_of_its_blender_calls_come_back() -> None:
    def bad_input(progress, on_main):
        raise UrushiInputError("no such file")

    def bad_call(progress, on_main):
        return on_main(lambda: bpy.data.images["no such image"])

    for work, error in ((bad_input, UrushiInputError), (bad_call, KeyError)):
        runner = jobs.JobRunner(work)
        runner.start()
        drive(runner)
        with pytest.raises(error):
            runner.outcome()


def test_join_cancels_and_waits_for_the_worker() -> None:
    def work(progress, on_main):
        while True:
            progress(0.5, "forever")
            time.sleep(0.001)

    runner = jobs.JobRunner(work)
    runner.start()
    assert runner.join(5.0)
    with pytest.raises(Cancelled):
        runner.outcome()


def test_run_inline_calls_blender_directly(empty_scene) -> None:
    seen = []
    name = jobs.run_inline(lambda progress, on_main: (progress(0.5, "half"), on_main(
        lambda: bpy.data.materials.new("inline").name))[1], lambda f, m: seen.append((f, m)))
    assert name == "inline" and seen == [(0.5, "half")]


def test_a_running_job_operator_is_greyed_out_with_a_reason(registered) -> None:
    from urushi.operators import _job

    cls = bpy.types.URUSHI_OT_calibrate
    _job._running.add(cls)
    try:
        assert not bpy.ops.urushi.calibrate.poll()
        with pytest.raises(RuntimeError, match="Calibrate R–m is running; Esc cancels it"):
            bpy.ops.urushi.calibrate()
    finally:
        _job._running.discard(cls)
    assert bpy.ops.urushi.calibrate.poll()


def test_how_the_last_job_ended_is_kept_on_the_class(registered) -> None:
    assert bpy.ops.urushi.library_load_presets() == {'FINISHED'}
    assert bpy.ops.urushi.calibrate() == {'FINISHED'}
    assert bpy.types.URUSHI_OT_calibrate.last_end == "finished"
    bpy.context.scene.urushi.library.clear()
    with pytest.raises(RuntimeError, match="at least 2"):
        bpy.ops.urushi.calibrate()
    assert bpy.types.URUSHI_OT_calibrate.last_end.startswith("error: ")
