"""Progress over all tasks of a farm run: one tqdm bar (stderr), or plain lines with ``--no-progress``.

The total grows while the run learns of new tasks (a prepared object adds its trial tasks).
"""

from __future__ import annotations

import sys

from tqdm import tqdm


class TaskProgress:
    """Counts finished tasks out of those known so far; ``note`` prints a line above the bar."""

    def __init__(self, label: str, plain: bool = False, stream=None):
        self.label, self.plain, self.done, self.total = label, plain, 0, 0
        self.stream = stream or sys.stderr
        self.bar = None if plain else tqdm(total=0, desc=label, unit="task", file=self.stream, dynamic_ncols=True)

    def add(self, n: int) -> None:
        self.total += n
        if self.bar is not None:
            self.bar.total = self.total
            self.bar.refresh()

    def finished(self, what: str) -> None:
        self.done += 1
        if self.bar is not None:
            self.bar.set_postfix_str(what, refresh=False)
            self.bar.update(1)
        else:
            print(f"[{self.done}/{self.total}] {self.label}: {what}", file=self.stream, flush=True)

    def note(self, text: str) -> None:
        if self.bar is not None:
            self.bar.write(text, file=self.stream)
        else:
            print(text, file=self.stream, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
