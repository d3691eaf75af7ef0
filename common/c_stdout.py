"""Keeping what C libraries print on stdout (file descriptor 1) out of the console's lines.

PyBullet prints ``argv[0]=`` on every connect and Blender prints ``Saved: ...`` and
``Time: ...`` for every still it writes; both reach fd 1 with printf, past Python's
``sys.stdout``, and break ``--progress-json`` lines and progress bars. PyBullet's import
and Blender's software OpenGL print their own noise on fd 2.
:func:`c_stdout_captured` (:func:`c_stderr_captured`) points fd 1 (fd 2) at a temporary file
meanwhile and hands back what was printed, so the caller drops the known noise and passes
the rest on (errors stay visible). Standard library only.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import re
import sys
import tempfile


def _flush_c_stdio() -> None:
    """fflush(NULL): what C code has in its stdio buffers goes out now, to wherever fd 1 points."""
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError, TypeError):  # no C library to ask (e.g. Windows): nothing to flush
        pass


class Captured:
    """What the C level printed on stdout inside :func:`c_stdout_captured` (``text``, set on exit)."""

    text: str = ""


@contextlib.contextmanager
def c_stdout_captured():
    """Point the C-level stdout (fd 1) at a temporary file meanwhile; yields a :class:`Captured`.

    Python's and C's buffers are flushed on the way in and out, so the caller's own
    output is neither lost nor reordered. stderr is untouched.
    """
    with _fd_captured(1, sys.stdout) as captured:
        yield captured


@contextlib.contextmanager
def c_stderr_captured():
    """The same for stderr (fd 2): for C code that prints known noise there (PyBullet's build-time line on import,
    the EGL messages of Blender's software OpenGL). What Python writes to ``sys.stderr`` meanwhile is captured too."""
    with _fd_captured(2, sys.stderr) as captured:
        yield captured


@contextlib.contextmanager
def _fd_captured(fd: int, stream):
    captured = Captured()
    stream.flush()
    _flush_c_stdio()
    saved = os.dup(fd)
    with tempfile.TemporaryFile() as sink:
        try:
            os.dup2(sink.fileno(), fd)
            yield captured
        finally:
            stream.flush()
            _flush_c_stdio()
            os.dup2(saved, fd)
            os.close(saved)
            sink.seek(0)
            captured.text = sink.read().decode("utf-8", "replace")


# Blender 4.x/5.x log lines: "00:02.697  render           | Saved: '/tmp/x.png'"
_LOG_PREFIX = re.compile(r"^\s*\d+:\d+\.\d+\s+\S+\s+\|\s*")


def is_noise(line: str, noise: tuple[str, ...]) -> bool:
    """Whether ``line`` (a log prefix like Blender's ``00:02.697  render  |`` stripped) starts with one of ``noise``."""
    body = _LOG_PREFIX.sub("", line).lstrip()
    return not body or body.startswith(noise)


def pass_on(text: str, noise: tuple[str, ...], stream=None) -> None:
    """Write the lines of ``text`` that are not ``noise`` (see :func:`is_noise`) to ``stream`` (stderr)."""
    stream = stream or sys.stderr
    for line in text.splitlines():
        if not is_noise(line, noise):
            stream.write(line + "\n")
    stream.flush()
