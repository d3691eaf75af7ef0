"""One helper for the add-on's long operators: run to the end, or one step per timer tick with Esc to cancel.

An operator that mixes in :class:`ModalJob` defines four hooks and gets ``execute`` (blocking:
scripts, tests, background mode), ``invoke`` (modal in the UI, progress in the status bar and
the window's progress indicator) and ``modal``:

- ``job_start(context) -> bool``: check the inputs and start; False (after a report) cancels.
- ``job_step(context) -> bool``: do one piece of work (or poll it); True when the job is done.
- ``job_cancel(context)``: stop work in flight (Esc, or an exception in the blocking loop).
- ``job_finish(context, cancelled) -> set``: report and return the operator's result.

and may override ``job_fraction`` (0..1) and ``job_status`` (the status-bar text).
"""

from __future__ import annotations

import time

import bpy


class ModalJob:
    timer_interval_s = 0.25  # seconds between modal steps
    blocking_poll_s = 0.0  # seconds to wait between steps when run to the end (a subprocess being polled)

    def job_fraction(self, context) -> float:
        return 0.0

    def job_status(self, context) -> str:
        return f"{self.bl_label} {100 * self.job_fraction(context):.0f} %"

    def execute(self, context):
        if not self.job_start(context):
            return {"CANCELLED"}
        try:
            while not self.job_step(context):
                if self.blocking_poll_s:
                    time.sleep(self.blocking_poll_s)
        except BaseException:
            self.job_cancel(context)
            raise
        return self.job_finish(context, cancelled=False)

    def can_run_modal(self, context) -> bool:
        """A modal handler needs a window (none in background mode)."""
        return not bpy.app.background and context.window is not None

    def invoke(self, context, event):
        if not self.can_run_modal(context):
            return self.execute(context)
        if not self.job_start(context):
            return {"CANCELLED"}
        wm = context.window_manager
        self._job_timer = wm.event_timer_add(self.timer_interval_s, window=context.window)
        wm.progress_begin(0, 1000)
        wm.modal_handler_add(self)
        context.workspace.status_text_set(f"{self.job_status(context)}  (Esc to cancel)")
        return {"RUNNING_MODAL"}

    def _end_modal(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._job_timer)
        wm.progress_end()
        context.workspace.status_text_set(None)

    def modal(self, context, event):
        if event.type == "ESC":
            self.job_cancel(context)
            self._end_modal(context)
            return self.job_finish(context, cancelled=True)
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        try:
            done = self.job_step(context)
        except BaseException:
            self.job_cancel(context)
            self._end_modal(context)
            raise
        for area in getattr(context.screen, "areas", None) or []:
            area.tag_redraw()
        if done:
            self._end_modal(context)
            return self.job_finish(context, cancelled=False)
        context.window_manager.progress_update(int(1000 * self.job_fraction(context)))
        context.workspace.status_text_set(f"{self.job_status(context)}  (Esc to cancel)")
        return {"RUNNING_MODAL"}
