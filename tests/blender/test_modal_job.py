"""The modal-job helper of the long operators, driven with stand-ins for Blender's context and events."""

from types import SimpleNamespace

import pytest

pytest.importorskip("bpy")

from bingrasp.addon.modal_job import ModalJob  # noqa: E402

pytestmark = [pytest.mark.blender, pytest.mark.compat]


class _WindowManager:
    def __init__(self):
        self.timers, self.handlers, self.progress = [], [], []

    def event_timer_add(self, interval, window=None):
        self.timers.append(interval)
        return "timer"

    def event_timer_remove(self, timer):
        self.timers.remove(0.25)

    def modal_handler_add(self, op):
        self.handlers.append(op)

    def progress_begin(self, lo, hi):
        self.progress.append(("begin", hi))

    def progress_update(self, value):
        self.progress.append(value)

    def progress_end(self):
        self.progress.append("end")


class _Job(ModalJob):
    bl_label = "Test Job"

    def __init__(self, steps, modal=True):
        self.steps, self.modal_ok = steps, modal
        self.log = []

    def can_run_modal(self, context):
        return self.modal_ok

    def job_start(self, context):
        self.log.append("start")
        self.done_steps = 0
        return True

    def job_step(self, context):
        self.done_steps += 1
        if self.done_steps == -1:
            raise RuntimeError
        return self.done_steps >= self.steps

    def job_fraction(self, context):
        return self.done_steps / self.steps

    def job_cancel(self, context):
        self.log.append("cancel")

    def job_finish(self, context, cancelled):
        self.log.append(("finish", cancelled))
        return {"CANCELLED"} if cancelled else {"FINISHED"}


def _context():
    status = []
    return SimpleNamespace(
        window="w", window_manager=_WindowManager(), screen=None, workspace=SimpleNamespace(status_text_set=status.append), status=status
    )


def test_modal_steps_on_timer_ticks_and_shows_progress():
    ctx, job = _context(), _Job(3)
    assert job.invoke(ctx, None) == {"RUNNING_MODAL"} and ctx.window_manager.handlers == [job]
    assert job.modal(ctx, SimpleNamespace(type="MOUSEMOVE")) == {"PASS_THROUGH"} and job.done_steps == 0
    assert job.modal(ctx, SimpleNamespace(type="TIMER")) == {"RUNNING_MODAL"}
    assert job.modal(ctx, SimpleNamespace(type="TIMER")) == {"RUNNING_MODAL"}
    assert job.modal(ctx, SimpleNamespace(type="TIMER")) == {"FINISHED"}
    assert job.log == ["start", ("finish", False)]
    assert ctx.window_manager.timers == [] and ctx.window_manager.progress[-1] == "end" and 666 in ctx.window_manager.progress
    assert ctx.status[-1] is None and "Test Job 33 %" in ctx.status[1]


def test_escape_cancels_and_cleans_up():
    ctx, job = _context(), _Job(5)
    job.invoke(ctx, None)
    job.modal(ctx, SimpleNamespace(type="TIMER"))
    assert job.modal(ctx, SimpleNamespace(type="ESC")) == {"CANCELLED"}
    assert job.log == ["start", "cancel", ("finish", True)] and ctx.window_manager.timers == []


def test_without_a_window_it_runs_to_the_end():
    ctx, job = _context(), _Job(4, modal=False)
    assert job.invoke(ctx, None) == {"FINISHED"} and job.done_steps == 4 and ctx.window_manager.handlers == []
