"""The job runner of long operators: the work in a worker thread, Blender calls on the main thread.

Blender's data may only be touched from the main thread, and the UI freezes while the main
thread computes. A job therefore runs its NumPy work in a worker thread; whatever must call
Blender (a render, a material) is handed back with ``on_main(fn)`` and run by :meth:`JobRunner.step`,
which the modal operator's timer calls (operators/_job.py). Progress is a fraction and a message
(core.util.progress); cancelling makes the worker's next progress report or ``on_main`` call raise
:class:`urushi.core.util.progress.Cancelled`, so the work stops at its next checkpoint.

No bpy here: the runner is plain threading, tested by driving :meth:`JobRunner.step` directly
(tests/bpy/test_jobs.py).
"""

from __future__ import annotations

import queue
import threading
import time
from typing import Any, Callable, TypeVar

from ..core.util.progress import Cancelled, ProgressCallback

T = TypeVar("T")
#: ``on_main(fn)`` runs ``fn()`` on Blender's main thread and returns its value (or raises its error).
OnMain = Callable[[Callable[[], T]], T]
#: ``work(progress, on_main)`` → result; runs in the worker thread (or inline, in background mode).
Work = Callable[[ProgressCallback, OnMain], Any]


def run_inline(work: Work, progress: ProgressCallback | None = None) -> Any:
    """Run ``work`` on the calling thread (``blender -b``, scripts): ``on_main`` calls directly.

    Examples
    --------
    >>> run_inline(lambda progress, on_main: on_main(lambda: 6 * 7))
    42
    """
    return work(progress or (lambda fraction, message: None), lambda fn: fn())


class JobRunner:
    """One job: ``start()`` it, call ``step()`` on the main thread until it returns False, then
    ``outcome()``. ``cancel()`` asks the work to stop at its next checkpoint.

    Examples
    --------
    >>> job = JobRunner(lambda progress, on_main: on_main(lambda: "done"))
    >>> job.start()
    >>> while job.step():
    ...     pass
    >>> job.outcome()
    'done'
    """

    def __init__(self, work: Work) -> None:
        self._work = work
        self._requests: queue.Queue = queue.Queue()
        self._cancel = threading.Event()
        self._thread = threading.Thread(target=self._main, name="urushi-job", daemon=True)
        self._result: Any = None
        self._error: BaseException | None = None
        #: Last progress the work reported: fraction in [0, 1] and a short message.
        self.fraction, self.message = 0.0, "starting"

    # ------------------------------------------------------------------ worker side

    def _main(self) -> None:
        try:
            self._result = self._work(self._progress, self._on_main)
        except BaseException as exc:  # handed to the main thread, reported there
            self._error = exc

    def _progress(self, fraction: float, message: str) -> None:
        if self._cancel.is_set():
            raise Cancelled()
        self.fraction, self.message = fraction, message

    def _on_main(self, fn: Callable[[], T]) -> T:
        if self._cancel.is_set():
            raise Cancelled()
        reply: queue.Queue = queue.Queue(maxsize=1)
        self._requests.put((fn, reply))
        ok, value = reply.get()
        if not ok:
            raise value
        return value

    # ------------------------------------------------------------------ main-thread side

    def start(self) -> None:
        """Start the worker thread."""
        self._thread.start()

    @property
    def cancelled(self) -> bool:
        return self._cancel.is_set()

    def step(self) -> bool:
        """Serve the worker's pending Blender calls; True while the job still runs."""
        while True:
            try:
                fn, reply = self._requests.get_nowait()
            except queue.Empty:
                break
            if self._cancel.is_set():
                reply.put((False, Cancelled()))
                continue
            try:
                reply.put((True, fn()))
            except BaseException as exc:
                reply.put((False, exc))
        return self._thread.is_alive()

    def cancel(self) -> None:
        """Ask the work to stop: its next progress report or Blender call raises ``Cancelled``."""
        self._cancel.set()

    def join(self, timeout_s: float) -> bool:
        """Cancel and wait up to ``timeout_s`` for the worker (Blender closing the operator),
        still serving its Blender calls meanwhile; True when it has stopped."""
        self.cancel()
        deadline = time.monotonic() + timeout_s
        while self.step() and time.monotonic() < deadline:
            self._thread.join(0.05)
        return not self._thread.is_alive()

    def outcome(self) -> Any:
        """The work's result; re-raises its error (``Cancelled`` when it was cancelled)."""
        if self._thread.is_alive():
            raise RuntimeError("the job is still running")
        if self._error is not None:
            raise self._error
        return self._result
