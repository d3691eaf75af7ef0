"""The grasp simulation as a subprocess the add-on can watch and cancel (no bpy here).

Blender's Python lacks pybullet and trimesh, so ``python -m bingrasp.sim run`` runs in
the interpreter set in the preferences. Its ``--progress-json`` output (one JSON
object per line) is read by a thread into a queue; :meth:`SimulationProcess.poll`
hands the parsed events to the modal operator without ever blocking Blender.
"""

from __future__ import annotations

import json
import queue
import subprocess
import threading
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class SimulationRequest:
    """What to simulate: mesh files (empty = built-in objects) into a library folder."""

    python: str
    library_dir: str
    meshes: list = field(default_factory=list)
    unit: str = "m"
    preset: str = ""
    workers: int = 1
    seed: int = 0
    extra_args: list = field(default_factory=list)

    def argv(self) -> list:
        """The command line, as an argument list (never a shell string)."""
        args = [self.python, "-m", "bingrasp.sim", "run", *map(str, self.meshes), "--out", str(self.library_dir)]
        args += ["--unit", self.unit, "--workers", str(int(self.workers)), "--seed", str(int(self.seed)), "--progress-json"]
        if self.preset:
            args += ["--preset", self.preset]
        return args + [str(a) for a in self.extra_args]


@dataclass
class SimulationStatus:
    """What the subprocess has told so far."""

    fraction: float = 0.0
    message: str = "starting"
    errors: list = field(default_factory=list)
    finished: bool = False
    returncode: int | None = None
    log_tail: list = field(default_factory=list)


def apply_event(status: SimulationStatus, event: dict) -> None:
    """Fold one progress event into ``status``.

    Understood keys: ``done``/``total`` (objects or trials), ``fraction``, ``object``
    or ``name`` (what is being worked on), ``message``, and ``error`` or ``reason``
    (with ``object``/``source``) for a failed input.
    """
    if "fraction" in event:
        status.fraction = float(event["fraction"])
    elif "done" in event and event.get("total"):
        status.fraction = float(event["done"]) / float(event["total"])
    name = event.get("object") or event.get("name") or event.get("source")
    error = event.get("error") or event.get("reason")
    if error and (event.get("event") in (None, "error", "object_failed", "failed") or event.get("status") == "failed"):
        status.errors.append(f"{name or 'simulation'}: {error}")
    if event.get("message"):
        status.message = str(event["message"])
    elif event.get("event") == "finished":
        status.message = f"{event.get('objects_done', 0)} objects done, {event.get('objects_failed', 0)} failed"
    elif name:
        status.message = f"{name}: {event.get('stage') or event.get('event', 'working')}"


class SimulationProcess:
    """A running ``bingrasp.sim`` subprocess with a non-blocking progress reader."""

    def __init__(self, request: SimulationRequest, cwd: str | None = None):
        self.request = request
        self.status = SimulationStatus()
        self._events: queue.Queue = queue.Queue()
        exe = Path(request.python).expanduser()
        if not exe.is_file():
            raise FileNotFoundError(f"simulation Python {request.python} not found; set it in the add-on preferences")
        self._proc = subprocess.Popen(
            request.argv(),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            text=True,
            bufsize=1,
            cwd=cwd,
        )
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self._proc.stdout:
            self._events.put(line.rstrip("\n"))
        self._events.put(None)

    def poll(self) -> SimulationStatus:
        """Take every line that arrived since the last call; never blocks."""
        while True:
            try:
                line = self._events.get_nowait()
            except queue.Empty:
                break
            if line is None:
                self.status.returncode = self._proc.wait()
                self.status.finished = True
                if self.status.returncode != 0 and not self.status.errors:
                    tail = " | ".join(self.status.log_tail[-3:]) or "no output"
                    self.status.errors.append(f"simulation exited with code {self.status.returncode}: {tail}")
                break
            self._handle_line(line)
        return self.status

    def _handle_line(self, line: str):
        try:
            event = json.loads(line)
        except json.JSONDecodeError:
            event = None
        if isinstance(event, dict):
            apply_event(self.status, event)
        elif line.strip():
            self.status.log_tail = (self.status.log_tail + [line.strip()])[-20:]

    def cancel(self, grace_s: float = 5.0) -> None:
        """Stop the subprocess: terminate, then kill if it does not exit within ``grace_s``."""
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=grace_s)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        self.status.finished = True
        self.status.returncode = self._proc.returncode
        self.status.message = "cancelled"
