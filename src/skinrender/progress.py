"""Progress lines on stderr, one helper for render and batch: a bar, plain log lines or JSON.

Modes (``--progress``):

- ``bar``: one line redrawn in place (at most ten times a second), cleared at the end;
- ``plain``: a whole line every ``PLAIN_SECONDS`` or every ``PLAIN_PERCENT`` % of the work, and
  at the end, for logs (CI) that keep every line;
- ``json``: one object per line, ``{"frame": 12, "total": 100, "fps": 5.1, "eta": 17.3, ...}``
  (plus ``job``, ``jobs_done``, ``jobs_total`` in a batch), at most ten a second and at the end;
- ``none``: nothing; ``auto``: ``bar`` on a terminal, else ``plain``.
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any, TextIO

from skinrender.terminal import printable

__all__ = ["PROGRESS_MODES", "ProgressLine", "resolve_mode"]

PROGRESS_MODES = ("auto", "bar", "plain", "json", "none")
REDRAW_SECONDS = 0.1  # bar and json: at most ten lines a second
PLAIN_SECONDS = 5.0
PLAIN_PERCENT = 10.0
BAR_WIDTH = 30


def resolve_mode(mode: str, stream: TextIO, quiet: bool = False) -> str:
    """The mode to draw: ``none`` when quiet, ``auto`` made ``bar`` on a terminal, else ``plain``."""
    if mode not in PROGRESS_MODES:
        raise ValueError(f"progress mode must be one of {', '.join(PROGRESS_MODES)}, got {mode!r}")
    if quiet:
        return "none"
    if mode == "auto":
        isatty = getattr(stream, "isatty", None)
        return "bar" if isatty is not None and isatty() else "plain"
    return mode


class ProgressLine:
    """``update(done, total, job=..., jobs_done=..., jobs_total=...)`` after each frame; ``close()`` at
    the end (or use it as a context manager). Rates and ETA are over the wall time since creation."""

    def __init__(self, mode: str = "auto", stream: TextIO | None = None, *, quiet: bool = False) -> None:
        self.stream = stream or sys.stderr
        self.mode = resolve_mode(mode, self.stream, quiet)
        self._started = time.perf_counter()
        self._last_draw = 0.0
        self._last_percent = -PLAIN_PERCENT
        self._drawn = False
        self._last: tuple[int, int, Any] | None = None

    def __enter__(self) -> ProgressLine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def update(self, done: int, total: int, **context: Any) -> None:
        """Report ``done`` of ``total`` frames; ``context`` (job, jobs_done, jobs_total) is shown too."""
        if self.mode == "none":
            return
        now = time.perf_counter()
        finished = done >= total
        percent = 100.0 * done / max(total, 1)
        state = (done, total, context.get("jobs_done"))
        if self.mode == "plain":
            # a line per stretch of time or work, at the end, and when a job of a batch ends
            due = (
                finished
                or now - self._last_draw >= PLAIN_SECONDS
                or percent - self._last_percent >= PLAIN_PERCENT
                or self._last is None
                or state[2] != self._last[2]
            )
            if not due or state == self._last:
                return
            self._last_percent = percent
        elif not finished and now - self._last_draw < REDRAW_SECONDS:
            return
        self._last_draw, self._last = now, state
        elapsed = now - self._started
        fps = done / elapsed if elapsed > 0 else 0.0
        eta = (total - done) / fps if fps > 0 else None
        self.stream.write(self._format(done, total, percent, fps, eta, context))
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        """Clear a bar (the other modes leave their lines)."""
        if self.mode == "bar" and self._drawn:
            self.stream.write("\r\x1b[2K")
            self.stream.flush()
        self._drawn = False

    def _format(
        self, done: int, total: int, percent: float, fps: float, eta: float | None, context: dict[str, Any]
    ) -> str:
        if self.mode == "json":
            record = {
                "frame": done,
                "total": total,
                "fps": round(fps, 2),
                "eta": None if eta is None else round(eta, 1),
                **context,
            }
            return json.dumps(record) + "\n"
        jobs = ""
        if "jobs_total" in context:
            failed = context.get("jobs_failed") or 0
            jobs = (
                f"jobs {context.get('jobs_done', 0)}/{context['jobs_total']}"
                + (f" ({failed} failed)" if failed else "")
                + "  "
            )
        job = f"  {printable(context['job'])}" if context.get("job") else ""  # a name from a manifest
        eta_text = "--" if eta is None else f"{eta:.0f} s"
        counts = f"{done}/{total} frames  {fps:5.1f} fps  eta {eta_text}"
        if self.mode == "bar":
            filled = int(BAR_WIDTH * done / max(total, 1))
            return f"\r\x1b[2K{jobs}[{'#' * filled}{'-' * (BAR_WIDTH - filled)}] {counts}{job}"
        return f"{jobs}{counts} ({percent:.0f} %){job}\n"
