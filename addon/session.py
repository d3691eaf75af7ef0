"""The add-on state that must outlive a single operator call: the grasp overlay.

Created by :func:`start` in register() and torn down by :func:`stop` in unregister(),
so enabling and disabling the add-on leaves nothing behind.
"""

from __future__ import annotations

from .overlay import GraspOverlay


class AddonSession:
    """Holder for the overlay (one per enabled add-on)."""

    def __init__(self):
        self.overlay = GraspOverlay()

    def close(self):
        self.overlay.hide()


_current: list = []


def start() -> AddonSession:
    stop()
    _current.append(AddonSession())
    return _current[0]


def stop() -> None:
    while _current:
        _current.pop().close()


def current() -> AddonSession:
    """The running session (register() starts one)."""
    if not _current:
        raise RuntimeError("the bingrasp add-on is not registered")
    return _current[0]
