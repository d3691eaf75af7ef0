"""Errors of the farm commands (a bad option, a missing engine, a task a signal killed)."""

from __future__ import annotations


class FarmError(RuntimeError):
    """A problem the user fixes (the message names the option and the fix)."""


class TaskKilled(RuntimeError):
    """A task's subprocess ended by a signal (SIGKILL, out of memory): Ray retries such a task."""

    def __reduce__(self):  # Ray ships exceptions between processes
        return (TaskKilled, self.args)
