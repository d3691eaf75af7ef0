"""Small C kernels of the ``fused`` backend (model/phase_sum.py, model/winograd.py), built on first use.

:func:`load` compiles a C source with the system C compiler (``$CC``, else ``cc``/``gcc``/``clang``) into a shared
library kept in ``$XDG_CACHE_HOME/bingrasp`` (else ``~/.cache/bingrasp``; a private temporary folder where that is
not writable), named by a hash of the source, the flags, the compiler and the architecture, so a changed source
builds anew and processes building at once each write a whole file. No ``-march`` flag: one library runs on any
CPU of the architecture (a kernel that wants AVX2 compiles that path with a function attribute and picks it at run
time). It returns None (the caller keeps its torch path) without a compiler, when the build or the load fails, or
with ``BINGRASP_NATIVE=0`` in the environment. Each kernel module checks its functions against a torch reference
once per process (its ``lru_cache``'d ``kernel()``) before handing them out.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
from pathlib import Path


def enabled() -> bool:
    """False with ``BINGRASP_NATIVE=0`` in the environment: no C kernels, the torch paths only."""
    return os.environ.get("BINGRASP_NATIVE", "1") != "0"


def compiler() -> str | None:
    """The C compiler to build with: ``$CC``, else the first of cc, gcc, clang on the PATH (None: there is none)."""
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")


def _cache_dir() -> Path:
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    path = Path(root) / "bingrasp"
    path.mkdir(parents=True, exist_ok=True)
    return path


def _build(cc: str, name: str, source: str, flags: tuple[str, ...] = ()) -> Path:
    """The library ``name-<hash>.so`` built from ``source`` (``-O3 -shared -fPIC`` and ``flags``), built if not cached."""
    key = hashlib.sha256(f"{source}\0{cc}\0{' '.join(flags)}\0{platform.machine()}\0{platform.system()}".encode()).hexdigest()[:16]
    try:
        folder = _cache_dir()
        lib = folder / f"{name}-{key}.so"
    except OSError:  # no writable cache: a private folder for this process
        folder = Path(tempfile.mkdtemp(prefix="bingrasp-"))
        lib = folder / f"{name}.so"
    if lib.exists():
        return lib
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        src, out = Path(tmp) / f"{name}.c", Path(tmp) / f"{name}.so"
        src.write_text(source)
        cmd = [cc, "-O3", "-shared", "-fPIC", *flags, "-o", str(out), str(src)]
        subprocess.run(cmd, check=True, capture_output=True, timeout=120)
        os.replace(out, lib)  # atomic: processes building at the same time each write a whole file
    return lib


def load(name: str, source: str, flags: tuple[str, ...] = ()) -> ctypes.CDLL | None:
    """The built library of ``source`` loaded by ctypes, or None (switched off, no compiler, build or load failed)."""
    if not enabled():
        return None
    cc = compiler()
    if not cc:
        return None
    try:
        return ctypes.CDLL(str(_build(cc, name, source, flags)))
    except (OSError, subprocess.SubprocessError):
        return None
