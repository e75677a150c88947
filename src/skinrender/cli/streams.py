"""The standard streams of a command: opened when the caller closed them, quiet when the reader left.

A process started with descriptor 0, 1 or 2 closed (cron, daemons, some CI runners) hands that
number to the next file it opens: a render's temporary output lands on fd 1 and ffmpeg writes
its log into the video. :func:`open_closed_descriptors` puts ``/dev/null`` there first.

Text written to a stream whose reader has gone (``skinrender info | head -1``) or to a broken
stderr cannot tell anyone anything, so it must not change what the command did:
:func:`guarded_streams` drops it quietly and the exit code stays that of the work (as ``git`` and
``ls`` end without a word when their reader leaves). Any other failure to write stdout (a full
disk under ``--report - > file``) is an output failure, exit 1.
"""

from __future__ import annotations

import errno
import os
import sys
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from typing import Any, TextIO

from skinrender.errors import OutputError
from skinrender.terminal import printable

__all__ = ["GuardedStream", "guarded_streams", "open_closed_descriptors", "printable_lines"]

_STREAMS = (("stdin", os.O_RDONLY, "r"), ("stdout", os.O_WRONLY, "w"), ("stderr", os.O_WRONLY, "w"))


def open_closed_descriptors() -> None:
    """Open ``/dev/null`` on each of descriptors 0, 1 and 2 that is closed, and give Python a
    stream on it where the interpreter found none (``sys.stdout`` is None then)."""
    for fd, (name, flags, mode) in enumerate(_STREAMS):
        try:
            os.fstat(fd)
            continue
        except OSError:
            pass
        # the lowest free number, so ``fd`` itself: 0 .. fd - 1 are open by now
        os.open(os.devnull, flags)
        os.set_inheritable(fd, True)  # children (ffmpeg, workers) get it as theirs
        if getattr(sys, name) is None:
            setattr(sys, name, open(fd, mode, closefd=False, errors="backslashreplace"))


class GuardedStream:
    """``stream`` whose write failures cannot fail the command (see the module docstring).

    After the first failure the stream's descriptor is pointed at ``/dev/null`` (so what the
    interpreter still flushes at exit, and what children write there, vanishes silently) and
    later text is dropped. ``output`` is True for stdout: a failure other than a reader that left
    is then raised as :class:`~skinrender.errors.OutputError`.
    """

    def __init__(self, stream: TextIO, output: bool) -> None:
        self.stream = stream
        self.output = output
        self.broken = False

    def write(self, text: str) -> int:
        if not self.broken:
            try:
                return self.stream.write(text)
            except OSError as exc:
                self._failed(exc)
        return len(text)

    def writelines(self, lines: Iterable[str]) -> None:
        for line in lines:
            self.write(line)

    def flush(self) -> None:
        if not self.broken:
            try:
                self.stream.flush()
            except OSError as exc:
                self._failed(exc)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.stream, name)

    def _failed(self, exc: OSError) -> None:
        self.broken = True
        try:
            null = os.open(os.devnull, os.O_WRONLY)
            try:
                os.dup2(null, self.stream.fileno())
            finally:
                os.close(null)
            self.stream.flush()  # what is still buffered goes to /dev/null now
        except (OSError, ValueError):  # a stream without a descriptor (a test's capture) just drops
            pass
        if self.output and exc.errno != errno.EPIPE:
            raise OutputError(f"cannot write to standard output: {exc.strerror or exc}") from exc


@contextmanager
def guarded_streams() -> Iterator[None]:
    """``sys.stdout`` and ``sys.stderr`` as :class:`GuardedStream` for the block, flushed at its end
    (a reader that left is noticed there, not as "Exception ignored" at interpreter exit)."""
    saved = sys.stdout, sys.stderr
    sys.stdout = GuardedStream(sys.stdout, output=True)
    sys.stderr = GuardedStream(sys.stderr, output=False)
    try:
        yield
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except OutputError:  # after a failed command only (main flushes after a success): its code stands
                pass
        sys.stdout, sys.stderr = saved


def printable_lines(text: str) -> str:
    """``text`` through :func:`~skinrender.terminal.printable` line by line: its own line breaks
    stay, every other control character is escaped."""
    return "\n".join(printable(line) for line in text.split("\n"))
