"""Progress of a simulation run: tqdm bars (overall and per object) or JSON lines for the add-on.

JSON lines (``--progress-json``), one object per line on stdout, flushed:

* ``{"event": "start", "objects_total": N}``
* ``{"event": "object", "object": NAME, "object_index": i, "objects_total": N, "done": d, "total": t, "stage": S}``
  with ``stage`` one of ``prepare``, ``trials``, ``skipped``, ``written`` and ``fraction`` the
  overall progress in [0, 1]
* ``{"event": "error", "object": NAME, "source": PATH, "reason": TEXT}``
* ``{"event": "finished", "objects_done": n, "objects_failed": m, "library": PATH, "seconds": s}``
"""

from __future__ import annotations

import json
import sys

from tqdm import tqdm


class Progress:
    """Reports a run's progress; ``json_lines`` selects the machine-readable form."""

    def __init__(self, total_objects: int, json_lines: bool = False, stream=None):
        self.json_lines = json_lines
        self.total_objects = total_objects
        self.stream = stream or sys.stdout
        self._overall = None
        self._bars: dict[str, tqdm] = {}
        if json_lines:
            self._emit({"event": "start", "objects_total": total_objects})
        else:
            self._overall = tqdm(total=total_objects, desc="objects", unit="obj", position=0, file=sys.stderr, dynamic_ncols=True)

    def _emit(self, record: dict) -> None:
        self.stream.write(json.dumps(record) + "\n")
        self.stream.flush()

    def object(self, name: str, index: int, done: int, total: int, stage: str) -> None:
        if self.json_lines:
            part = 1.0 if stage in ("written", "skipped") else (done / total if total else 0.0)
            fraction = (index + part) / self.total_objects if self.total_objects else 1.0
            self._emit(
                {
                    "event": "object",
                    "object": name,
                    "object_index": index,
                    "objects_total": self.total_objects,
                    "done": done,
                    "total": total,
                    "stage": stage,
                    "fraction": round(fraction, 4),
                }
            )
            return
        bar = self._bars.get(name)
        if bar is None and stage == "trials":
            bar = self._bars[name] = tqdm(
                total=total, desc=name, unit="cand", position=1 + len(self._bars) % 2, leave=False, file=sys.stderr, dynamic_ncols=True
            )
        if bar is not None:
            bar.n = done
            bar.refresh()
        if stage in ("written", "skipped"):
            if bar is not None:
                bar.close()
                self._bars.pop(name, None)
            self._overall.update(1)
            self._overall.set_postfix_str(f"{name} {stage}")

    def error(self, name: str, source: str, reason: str) -> None:
        if self.json_lines:
            self._emit({"event": "error", "object": name, "source": source, "reason": reason})
        else:
            tqdm.write(f"error: {source}: {reason}", file=sys.stderr)
            self._overall.update(1)

    def finished(self, done: int, failed: int, library: str, seconds: float) -> None:
        if self.json_lines:
            self._emit(
                {"event": "finished", "objects_done": done, "objects_failed": failed, "library": library, "seconds": round(seconds, 2)}
            )
        else:
            for bar in self._bars.values():
                bar.close()
            self._overall.close()
