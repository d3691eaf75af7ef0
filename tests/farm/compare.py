"""Comparing two output folders file by file: what must be equal between a plain run and a farm run.

Equal byte for byte: every file, except the fields that record how a run went
rather than what it made: an object file's ``timings`` (wall-clock seconds) and
``sim_config.json``'s ``workers``; ``index.sqlite`` is compared by its rows (SQLite's
pages depend on the order of the inserts). Scratch files (``.tmp``, ``cache/``) are left out.
"""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

RUN_RECORD_FIELDS = {"objects": ("timings",), "sim_config.json": ("workers",)}


def files_of(root: Path) -> list[str]:
    root = Path(root)
    return sorted(
        str(p.relative_to(root))
        for p in root.rglob("*")
        if p.is_file() and not p.name.startswith(".") and "cache" not in p.relative_to(root).parts
    )


def _sqlite_rows(path: Path) -> dict:
    conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        tables = [r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table' ORDER BY name")]
        return {t: sorted(map(repr, conn.execute(f"SELECT * FROM {t}"))) for t in tables}
    finally:
        conn.close()


def _without(doc: dict, fields) -> dict:
    return {k: v for k, v in doc.items() if k not in fields}


def differences(a: Path, b: Path) -> list[str]:
    """What differs between folders ``a`` and ``b`` (empty: the same data)."""
    a, b = Path(a), Path(b)
    fa, fb = files_of(a), files_of(b)
    out = [f"only in {a}: {p}" for p in sorted(set(fa) - set(fb))] + [f"only in {b}: {p}" for p in sorted(set(fb) - set(fa))]
    for rel in sorted(set(fa) & set(fb)):
        pa, pb = a / rel, b / rel
        if rel.endswith(".sqlite"):
            if _sqlite_rows(pa) != _sqlite_rows(pb):
                out.append(f"{rel}: rows differ")
            continue
        fields = RUN_RECORD_FIELDS.get(rel) or (RUN_RECORD_FIELDS["objects"] if rel.startswith("objects/") else None)
        if fields:
            da, db = json.loads(pa.read_text()), json.loads(pb.read_text())
            if _without(da, fields) != _without(db, fields):
                keys = sorted(k for k in set(da) | set(db) if da.get(k) != db.get(k))
                out.append(f"{rel}: differs in {keys}")
            continue
        if pa.read_bytes() != pb.read_bytes():
            out.append(f"{rel}: bytes differ")
    return out
