"""A small progress bar on stderr, drawn only when stderr is a terminal."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """``done/total`` with a bar and the elapsed time; silent when not on a terminal."""

    def __init__(
        self, total: int, *, label: str = "evaluate", stream: TextIO | None = None
    ) -> None:
        self.total = total
        self.done = 0
        self.failed = 0
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)()) and total > 0
        self._start = time.monotonic()
        self._last_draw = 0.0

    def advance(self, *, failed: bool = False) -> None:
        self.done += 1
        self.failed += int(failed)
        now = time.monotonic()
        # Redraw at most ten times a second, and always for the last record.
        if self.enabled and (self.done == self.total or now - self._last_draw >= 0.1):
            self._last_draw = now
            self._draw(now)

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()

    def _draw(self, now: float) -> None:
        width = 30
        filled = round(width * self.done / self.total)
        bar = "#" * filled + "-" * (width - filled)
        extra = f", {self.failed} failed" if self.failed else ""
        self.stream.write(
            f"\r{self.label} [{bar}] {self.done}/{self.total} {now - self._start:6.1f}s{extra}"
        )
        self.stream.flush()
