"""The processes a worker started (an encoder), found so that stopping a stuck worker stops them too.

ffmpeg runs in its own session (so that Ctrl-C reaches only Python, see
:mod:`skinrender.output.video`), so killing a worker's process group would miss it, and once the
worker is gone its children belong to init and can no longer be told apart. The batch therefore
notes a stuck worker's descendants (from ``/proc``, where the system has it) before it stops the
worker. A process is named by its pid and its start time, so a pid reused later is never killed.
"""

from __future__ import annotations

import os
import signal

PROC = "/proc"

Process = tuple[int, int]  # pid, start time in clock ticks since boot (field 22 of /proc/PID/stat)


def _stat(pid: int) -> tuple[int, int] | None:
    """(parent pid, start time) of ``pid``, or None once it is gone."""
    try:
        with open(f"{PROC}/{pid}/stat", "rb") as file:
            text = file.read()
    except OSError:
        return None
    # "pid (comm) state ppid ... starttime ...": the name may hold spaces and parentheses.
    fields = text[text.rfind(b")") + 2 :].split()
    try:
        return int(fields[1]), int(fields[19])
    except (IndexError, ValueError):
        return None


def descendants(pid: int) -> list[Process]:
    """Every living process below ``pid`` (children, their children, ...); empty without /proc."""
    try:
        names = os.listdir(PROC)
    except OSError:
        return []
    children: dict[int, list[Process]] = {}
    for name in names:
        if name.isdigit() and (stat := _stat(int(name))) is not None:
            children.setdefault(stat[0], []).append((int(name), stat[1]))
    found: list[Process] = []
    todo = [pid]
    while todo:
        for child in children.get(todo.pop(), ()):
            found.append(child)
            todo.append(child[0])
    return found


def kill(processes: list[Process]) -> None:
    """SIGKILL each of ``processes`` that is still the process it was when it was found."""
    for pid, started in processes:
        stat = _stat(pid)
        if stat is not None and stat[1] == started:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass  # it ended just now
