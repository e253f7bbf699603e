"""The shape every Urushi operator shares: a poll that says why not, errors turned into reports.

An operator subclasses :class:`UrushiOperator` together with ``bpy.types.Operator`` and writes
``run(context)`` instead of ``execute``: bad input raised there as
:class:`urushi.core.util.errors.UrushiError` (or ``OSError`` from a file) becomes one ERROR
report and ``{'CANCELLED'}``, the status the UI and ``bpy.ops`` callers see. A poll that can
fail writes ``unavailable(context)``, which returns the reason shown on the greyed button
(``poll_message_set``) or None.

Long operators use :class:`urushi.operators._job.JobOperator`, built on this one.
"""

from __future__ import annotations

from typing import Iterable

import bpy

from ..addon.messages import in_blender_words
from ..core.util.errors import UrushiError


class UrushiOperator:
    """Mixin for ``bpy.types.Operator``: ``run`` + ``unavailable`` instead of ``execute`` + ``poll``.

    Examples
    --------
    >>> class URUSHI_OT_hello(UrushiOperator, bpy.types.Operator):
    ...     bl_idname, bl_label = "urushi.hello", "Hello"
    ...     def run(self, context):
    ...         self.report({'INFO'}, "hello")
    """

    bl_options = {'REGISTER', 'UNDO'}
    #: Exceptions that are the user's input, not a bug: reported, never a traceback.
    handled: tuple[type[BaseException], ...] = (UrushiError, OSError)

    @classmethod
    def unavailable(cls, context: bpy.types.Context) -> str | None:
        """Why the operator cannot run now (shown on the greyed button), or None."""
        return None

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        reason = cls.unavailable(context)
        if reason is not None:
            cls.poll_message_set(reason)
        return reason is None

    def run(self, context: bpy.types.Context) -> set[str] | None:
        """The operator's work; None means ``{'FINISHED'}``."""
        raise NotImplementedError

    def execute(self, context: bpy.types.Context) -> set[str]:
        try:
            status = self.run(context)
        except self.handled as exc:
            self.report({'ERROR'}, in_blender_words(str(exc)))
            return {'CANCELLED'}
        return {'FINISHED'} if status is None else status

    def warn(self, lines: Iterable[str]) -> None:
        """One WARNING report per line (a result's warnings)."""
        for line in lines:
            self.report({'WARNING'}, line)


def no_active_sample(context: bpy.types.Context) -> str | None:
    """The reason of operators on the active library sample, or None when there is one."""
    from ..addon import library

    if library.active_sample(context.scene) is None:
        return "No active sample: select one in the library list (or Load Paper Presets)"
    return None
