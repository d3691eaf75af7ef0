"""Running one command of a task: argument list (no shell), dies with its parent, output kept.

A task's worker process can be killed (SIGKILL, a lost node); its command must not
live on as an orphan, so on Linux the child asks the kernel for SIGKILL when its
parent dies (``PR_SET_PDEATHSIG``). A command a signal ended raises ``TaskKilled``,
which the Ray tasks retry; other exit codes are returned to the caller.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass

from .errors import TaskKilled

PR_SET_PDEATHSIG = 1
TAIL_CHARS = 4000


def _die_with_parent() -> None:  # runs in the child between fork and exec
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except OSError:
        pass


@dataclass(frozen=True)
class CommandResult:
    argv: tuple[str, ...]
    returncode: int
    seconds: float  # wall time, s
    output_tail: str  # the last TAIL_CHARS characters of stdout and stderr together


def run_command(argv: list[str], env: dict | None = None, timeout_s: float | None = None) -> CommandResult:
    """Run ``argv``; raise TaskKilled when a signal ended it (or ``timeout_s`` seconds passed)."""
    started = time.perf_counter()
    kwargs = {"preexec_fn": _die_with_parent} if sys.platform.startswith("linux") else {}
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, errors="replace", **kwargs)
    try:
        output, _ = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        output, _ = proc.communicate()
        raise TaskKilled(f"{argv[:4]}... ran past {timeout_s} s and was killed; output: {output[-TAIL_CHARS:]}") from None
    result = CommandResult(tuple(argv), proc.returncode, time.perf_counter() - started, output[-TAIL_CHARS:])
    if proc.returncode < 0:
        name = signal.Signals(-proc.returncode).name if -proc.returncode in signal.valid_signals() else str(-proc.returncode)
        raise TaskKilled(f"{' '.join(argv[:6])}... was killed by {name}; output: {result.output_tail[-1000:]}")
    return result


def child_env(extra: dict | None = None) -> dict:
    """This process's environment plus ``extra`` (a copy: nothing global changes)."""
    env = dict(os.environ)
    env.update(extra or {})
    return env
