"""Processes and sockets of one farm run, read from /proc (Linux): no psutil needed.

A run is started by the test as a subprocess; everything it starts (the namespace's
Ray driver, GCS, raylet, workers, generate.py processes) is a descendant of that
process, so the tests look only at those and end only those, by pid.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from pathlib import Path

LISTEN = "0A"


def _ppid(pid: int) -> int | None:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return int(stat.rsplit(")", 1)[1].split()[1])


def descendants(root: int) -> list[int]:
    """Pids of every living descendant of ``root``."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            parent = _ppid(int(entry))
            if parent is not None:
                children.setdefault(parent, []).append(int(entry))
    out, todo = [], [root]
    while todo:
        for child in children.get(todo.pop(), []):
            out.append(child)
            todo.append(child)
    return out


def cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
    except OSError:
        return ""


def net_namespace(pid: int | str) -> str | None:
    try:
        return os.readlink(f"/proc/{pid}/ns/net")
    except OSError:
        return None


def interfaces(pid: int) -> list[str]:
    """Network interfaces in ``pid``'s namespace."""
    lines = Path(f"/proc/{pid}/net/dev").read_text().splitlines()[2:]
    return [line.split(":")[0].strip() for line in lines]


def listening_inodes(pid: int | str) -> set[str]:
    """Socket inodes in LISTEN state in ``pid``'s network namespace (TCP over IPv4 and IPv6)."""
    found = set()
    for name in ("tcp", "tcp6"):
        try:
            rows = Path(f"/proc/{pid}/net/{name}").read_text().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            cols = row.split()
            if len(cols) > 9 and cols[3] == LISTEN:
                found.add(cols[9])
    return found


def socket_inodes(pid: int) -> set[str]:
    """Inodes of the sockets ``pid`` holds open."""
    found = set()
    try:
        for fd in os.listdir(f"/proc/{pid}/fd"):
            try:
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            m = re.match(r"socket:\[(\d+)\]", target)
            if m:
                found.add(m.group(1))
    except OSError:
        pass
    return found


def host_listeners_of(pids: set[int]) -> list[str]:
    """Lines of ``ss -ltnp`` (the host's network) that belong to any of ``pids``."""
    out = subprocess.run(["ss", "-ltnpH"], capture_output=True, text=True, timeout=30, check=False).stdout
    return [line for line in out.splitlines() if any(f"pid={p}," in line for p in pids)]


def kill_all(pids) -> None:
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def wait_gone(seen: dict[int, str], timeout_s: float) -> list[int]:
    """Pids of ``seen`` (pid -> command line) still alive, with the same command line, after ``timeout_s`` seconds.

    Comparing the command line keeps a pid the system gave to another process since out of it.
    """
    deadline = time.monotonic() + timeout_s
    alive = list(seen)
    while True:
        alive = [p for p in alive if Path(f"/proc/{p}").exists() and "zombie" not in _state(p) and cmdline(p) == seen[p]]
        if not alive or time.monotonic() >= deadline:
            return alive
        time.sleep(0.1)


def _state(pid: int) -> str:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("State:"):
                return line
    except OSError:
        return "zombie"
    return ""
