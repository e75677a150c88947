"""A one-line progress bar on stderr (only when it is a terminal)."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    """``update(done, total)`` redraws at most ten times a second; the line is cleared on exit."""

    WIDTH = 30

    def __init__(self, enabled: bool, stream=None) -> None:
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self._started = time.perf_counter()
        self._last_draw = 0.0

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc) -> None:
        if self.enabled and self._last_draw:
            self.stream.write("\r\x1b[2K")
            self.stream.flush()

    def update(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self._last_draw < 0.1 and done < total:
            return
        self._last_draw = now
        elapsed = now - self._started
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else 0.0
        filled = int(self.WIDTH * done / max(total, 1))
        bar = "#" * filled + "-" * (self.WIDTH - filled)
        self.stream.write(f"\r[{bar}] {done}/{total} frames  {rate:5.1f} fps  eta {eta:4.0f} s")
        self.stream.flush()
