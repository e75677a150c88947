"""Side outputs of the commands: reports and JSON metrics (``-``: stdout), written atomically like
every output, and warnings on stderr.

When a report goes to stdout, stdout carries nothing else (the commands' text goes to stderr), so
``skinrender diff a b --json - | jq`` reads pure JSON.
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any, TextIO

from skinrender.atomic import check_replaceable, write_json
from skinrender.errors import Interrupted, OptionError, OutputError, OutputExistsError, SkinrenderError
from skinrender.terminal import printable

__all__ = ["STDOUT", "check_free", "print_warnings", "reporting_failure", "text_stream", "write_report"]

STDOUT = "-"
MAX_WARNINGS_SHOWN = 5


def check_free(path: str | None, overwrite: bool, stdout: bool = True) -> None:
    """Refuse before any work when ``path`` exists and may not be replaced (``-`` is stdout where
    ``stdout``; a report is, a picture is not).

    Only a regular file (or a link to one) is ever replaced, and only with ``overwrite``: a
    device, FIFO, socket or folder is refused even then (:func:`skinrender.atomic.check_replaceable`).
    """
    if not path or (stdout and path == STDOUT):
        return
    check_replaceable(path, hint=f"give another path, or {STDOUT} for stdout" if stdout else "give another path")
    if not overwrite and os.path.lexists(path):
        raise OutputExistsError(f"{path} exists; use --overwrite to replace it")


def write_report(path: str, data: dict, overwrite: bool) -> None:
    """``data`` as JSON to ``path``, or to stdout for ``-``."""
    if path == STDOUT:
        json.dump(data, sys.stdout, indent=2)
        sys.stdout.write("\n")
        sys.stdout.flush()
    else:
        write_json(path, data, existing="overwrite" if overwrite else "refuse")


@contextmanager
def reporting_failure(path: str | None, overwrite: bool, *, counted: bool, **known: Any) -> Iterator[None]:
    """Write the report of a run that fails inside the block, then let the failure go on.

    A report that was promised describes this run even when it fails: ``known`` (what the run is:
    its model and output, or its manifest), the error, the exit code and, where ``counted``, the
    frames it left published (a render knows them; an interrupted batch's are in its outputs,
    not here). Without it an earlier run's report at the same path (``--overwrite``) would go on
    saying that run's frames are there. If this report cannot be written either, the run's own
    error is still the one shown, and a warning says the report is missing.
    """
    try:
        yield
    except (SkinrenderError, KeyboardInterrupt) as exc:
        if path:
            failure = exc if isinstance(exc, SkinrenderError) else Interrupted("interrupted")
            message = failure.spelled("flag") if isinstance(failure, OptionError) else str(failure)
            frames = {"frames": failure.frames_published} if counted else {}
            try:
                write_report(path, {**known, **frames, "error": message, "exit_code": failure.exit_code}, overwrite)
            except OutputError as reason:
                print(printable(f"warning: no report was written: {reason}"), file=sys.stderr)
        raise


def text_stream(*reports: str | None) -> TextIO:
    """Where a command's human-readable text goes: stderr when a report is written to stdout."""
    return sys.stderr if STDOUT in reports else sys.stdout


def print_warnings(warnings: Sequence[str], model: str | None, name: str | None = None) -> None:
    """What the loader repaired, on stderr, capped (all of them: `skinrender info MODEL`).

    ``name`` prefixes each line (default: the model's file name; a batch passes the job's, from
    its manifest); every line is escaped (:func:`~skinrender.terminal.printable`).
    """
    name = name or (os.path.basename(model) if model else "dancer")
    shown = MAX_WARNINGS_SHOWN if len(warnings) > MAX_WARNINGS_SHOWN + 1 else len(warnings)
    for line in warnings[:shown]:
        print(printable(f"warning: {name}: {line}"), file=sys.stderr)
    if len(warnings) > shown:
        print(
            printable(
                f"warning: {name}: ... and {len(warnings) - shown} more (`skinrender info {model or ''}` lists them all)"
            ),
            file=sys.stderr,
        )
