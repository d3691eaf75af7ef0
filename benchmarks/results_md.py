"""benchmarks/RESULTS.md: each benchmark replaces its own section with what it printed.

A section starts with ``## <name>`` and holds the date, the CPU model, the cores this process
may use, the instruction set (from /proc/cpuinfo; oneDNN's own choice where torch is loaded),
the command that produced it, and the figures as printed. Other sections are kept as they are.

Use from a benchmark script::

    from results_md import record
    record("GG-CNN inference", lines)   # lines: the figures exactly as printed
"""

from __future__ import annotations

import datetime
import os
import platform
import re
import shlex
import sys
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "RESULTS.md"
HEADER = "# Benchmark results\n\nWritten by the scripts in `benchmarks/`: each replaces its own section. Figures drift by up to 25 % from minute to minute on shared machines: compare ratios within one section.\n"


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), or the platform's processor string."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def isa() -> str:
    """The widest vector extensions the CPU reports: AMX, AVX-512 (BF16) or AVX2, and torch's capability if loaded."""
    try:
        flags = set(re.search(r"^flags\s*:(.*)$", Path("/proc/cpuinfo").read_text(), re.M).group(1).split())
    except (OSError, AttributeError):
        flags = set()
    found = [
        name
        for flag, name in (("amx_tile", "AMX"), ("avx512_bf16", "AVX-512 BF16"), ("avx512f", "AVX-512"), ("avx2", "AVX2"))
        if flag in flags
    ]
    text = ", ".join(found) or "no AVX2"
    torch = sys.modules.get("torch")
    if torch is not None:
        text += f"; torch capability {torch.backends.cpu.get_cpu_capability()}"
    if os.environ.get("ONEDNN_MAX_CPU_ISA"):
        text += f"; ONEDNN_MAX_CPU_ISA={os.environ['ONEDNN_MAX_CPU_ISA']}"
    return text


def cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def section_text(name: str, lines: list[str], command: list[str] | None = None) -> str:
    """The Markdown of one section: heading, provenance, the figures in a code block."""
    cmd = " ".join(shlex.quote(a) for a in (command if command is not None else ["python", *sys.argv]))
    when = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    body = "\n".join(lines).rstrip("\n")
    return f"## {name}\n\n{when}; {cpu_model()}, {cores()} cores, {isa()}\n\n`{cmd}`\n\n```\n{body}\n```\n"


def replace_section(text: str, name: str, section: str) -> str:
    """``text`` with section ``name`` replaced by ``section`` (appended when it is not there yet)."""
    if not text.strip():
        text = HEADER
    pattern = re.compile(rf"^## {re.escape(name)}\n.*?(?=^## |\Z)", re.S | re.M)
    if pattern.search(text):
        return pattern.sub(lambda _m: section + "\n", text, count=1).rstrip("\n") + "\n"
    return text.rstrip("\n") + "\n\n" + section


def record(name: str, lines: list[str], command: list[str] | None = None, path: Path = RESULTS) -> Path:
    """Replace section ``name`` of RESULTS.md with ``lines`` (the figures as printed); atomic."""
    old = path.read_text() if path.exists() else ""
    new = replace_section(old, name, section_text(name, lines, command))
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(new)
    os.replace(tmp, path)
    return path
