"""Long operators that never freeze the UI: :class:`JobOperator` runs its work through
:class:`urushi.addon.jobs.JobRunner`.

Started from the UI (a button, F3, a file browser: ``options.is_invoke``) the operator is modal:
``prepare`` reads the settings on the main thread, the returned work runs in a worker thread, a
timer serves its Blender calls and shows its progress (cursor progress, status bar, and the
``on_progress`` hook for a panel), Esc cancels, and ``apply`` stores the result on the main thread.
Called from a script or in background mode (``blender -b``) the same work runs inline, so
``bpy.ops`` returns the final status.

Files a job writes go through :attr:`JobOperator.staging` (``staging.file(final)`` in ``prepare``,
written by the work), the same :class:`~urushi.core.util.atomic.Staging` the command line uses:
they are moved into place together after the work succeeded and before ``apply`` (which may load
them), and removed when the work fails or is cancelled — a failed job writes no file (issue 15).
"""

from __future__ import annotations

from typing import Any, Callable

import bpy

from ..addon import jobs
from ..addon.messages import in_blender_words
from ..core.util.atomic import Staging
from ..core.util.progress import Cancelled
from ._base import UrushiOperator

#: The job operator classes now running (one job at a time per operator). Classes, not
#: ``bl_idname``: an operator instance reads its idname as "URUSHI_OT_x", its class as "urushi.x".
_running: set[type] = set()


class JobOperator(UrushiOperator):
    """Mixin for a long ``bpy.types.Operator``: write ``prepare`` (→ work) and ``apply``."""

    #: Timer period [s] of the modal loop: progress redraws and Blender calls are served this often.
    TIMER_S = 0.05
    #: How the operator's last job ended: "finished", "cancelled" or "error: …" (set on the class,
    #: so a script or the GUI tests can read ``bpy.types.URUSHI_OT_x.last_end`` after a modal run).
    last_end = ""

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        if cls in _running:
            cls.poll_message_set(f"{cls.bl_label} is running; Esc cancels it")
            return False
        return super().poll(context)

    def prepare(self, context: bpy.types.Context) -> jobs.Work:
        """Read and check the inputs (main thread); return ``work(progress, on_main)``.

        Output files: ask ``self.staging.file(final)`` here (not in the worker thread) for the path
        the work writes to."""
        raise NotImplementedError

    def apply(self, context: bpy.types.Context, result: Any) -> set[str] | None:
        """Store the work's result (main thread); None means ``{'FINISHED'}``."""
        raise NotImplementedError

    def on_progress(self, context: bpy.types.Context, fraction: float, message: str) -> None:
        """Hook: show progress in a panel too (default: status bar and cursor only)."""

    def on_end(self, context: bpy.types.Context, error: str | None) -> None:
        """Hook: the job ended; ``error`` is None after ``apply``, else "cancelled" or the error."""

    def run(self, context: bpy.types.Context) -> set[str]:
        self.staging = Staging()
        try:
            work = self.prepare(context)
        except BaseException:
            self.staging.abort()
            raise
        if self.options.is_invoke and not bpy.app.background and context.window is not None:
            return self._start(context, work)
        return self._conclude(context, lambda: jobs.run_inline(work, lambda f, m: self.on_progress(context, f, m)))

    def _conclude(self, context: bpy.types.Context, result_of: Callable[[], Any]) -> set[str]:
        """Commit the staged files and apply the result, or report why there is none (cancelled, bad
        input); the staged files are removed unless committed."""
        try:
            result = result_of()
            self.staging.commit()  # all files of the job, or (a blocked destination) none
            status = self.apply(context, result)
        except Cancelled:
            self._ended(context, "cancelled")
            self.report({'WARNING'}, f"{self.bl_label} cancelled")
            return {'CANCELLED'}
        except self.handled as exc:
            self._ended(context, f"error: {exc}")
            self.report({'ERROR'}, in_blender_words(str(exc)))
            return {'CANCELLED'}
        finally:
            self.staging.abort()
        self._ended(context, None)
        return {'FINISHED'} if status is None else status

    def _ended(self, context: bpy.types.Context, error: str | None) -> None:
        type(self).last_end = error or "finished"
        self.on_end(context, error)

    # ------------------------------------------------------------------ modal

    def _start(self, context: bpy.types.Context, work: jobs.Work) -> set[str]:
        self._runner = jobs.JobRunner(work)
        self._runner.start()
        _running.add(type(self))
        wm = context.window_manager
        self._timer = wm.event_timer_add(self.TIMER_S, window=context.window)
        wm.modal_handler_add(self)
        wm.progress_begin(0, 100)
        self.on_progress(context, 0.0, "starting")
        return {'RUNNING_MODAL'}

    def _show(self, context: bpy.types.Context) -> None:
        runner = self._runner
        context.window_manager.progress_update(int(100 * runner.fraction))
        if context.workspace is not None:
            context.workspace.status_text_set(
                f"{self.bl_label}: {runner.message} ({100 * runner.fraction:.0f} %) · Esc to cancel")
        self.on_progress(context, runner.fraction, runner.message)
        if context.area is not None:
            context.area.tag_redraw()

    def _stop(self, context: bpy.types.Context) -> None:
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        if context.workspace is not None:
            context.workspace.status_text_set(None)
        _running.discard(type(self))

    def modal(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        if event.type == 'ESC':
            self._runner.cancel()
            return {'RUNNING_MODAL'}
        if event.type != 'TIMER':
            return {'PASS_THROUGH'}
        if self._runner.step():
            self._show(context)
            return {'RUNNING_MODAL'}
        self._stop(context)
        return self._conclude(context, self._runner.outcome)

    def cancel(self, context: bpy.types.Context) -> None:
        """Blender ends the operator (a file is loaded, the window closes): stop the work."""
        self._runner.join(5.0)
        self.staging.abort()
        self._stop(context)
        self._ended(context, "cancelled")
