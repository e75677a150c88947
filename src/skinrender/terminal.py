"""Text from files made safe to print: names in a model, a manifest or a folder listing; and the
last flush of the standard streams before a process leaves at once (:func:`leave`).

A clip, joint, mesh or generator name is whatever the file's author wrote, and a terminal obeys
the control characters in it (``ESC]52`` writes the clipboard, ``ESC[2J`` clears the screen, a
bare CR overwrites the line before it). Every line that prints file content passes the content
through :func:`printable` first; JSON output escapes the same characters by itself.
"""

from __future__ import annotations

import os
import re
import sys
from typing import NoReturn

__all__ = ["leave", "printable"]

# C0 controls, DEL and the C1 range (a terminal takes U+009B as a one-character ESC[), plus the
# Unicode line and paragraph separators and the bidirectional overrides, which reorder what follows.
_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069]")


def printable(text: str) -> str:
    """``text`` with every control character written as its Python escape (``\\x1b``, ``\\n``),
    the way a ``!r`` in a warning shows it; letters of every script are kept as they are."""
    return _CONTROL.sub(lambda match: match.group().encode("unicode_escape").decode("ascii"), text)


def leave(code: int) -> NoReturn:
    """End this process now with ``code``, its standard streams flushed but no interpreter
    teardown (exit handlers, module cleanup): for a process whose teardown would hang or lie."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass  # a reader that left: nothing more can be said
    os._exit(code)
