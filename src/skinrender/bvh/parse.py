"""Read a BVH file (Biovision hierarchy) into arrays: the joint tree in file order and the frame table.

Grammar (words separated by spaces or tabs, lines ending in LF or CRLF)::

    HIERARCHY
    ROOT name { OFFSET x y z   CHANNELS n c1 ... cn   JOINT name { ... }   End Site { OFFSET x y z } }
    ROOT name { ... }            several roots: several trees
    MOTION
    Frames: F
    Frame Time: T
    F lines of C numbers         C = the sum of every CHANNELS count, in hierarchy order

Inside a block OFFSET, CHANNELS and the child blocks come in any order; a channel is one of
``Xposition Yposition Zposition Xrotation Yrotation Zrotation`` (any case), in any count and order,
on any joint. A name is the rest of its line (``JOINT Bip01 L Thigh``), and a ``{`` may end it.

The header is read line by line (it holds at most ``Limits.max_nodes`` joints); the frame table,
nearly all of a file, is parsed by numpy in one pass, and only a table that fails that pass is
read again line by line, to say which line is wrong.
"""

from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass

import numpy as np

from skinrender.asset import frozen_array
from skinrender.errors import BvhLoadError
from skinrender.inputs import read_regular
from skinrender.limits import Limits, check_limit
from skinrender.options import whole_number

__all__ = ["POSITION", "ROTATION", "Motion", "read_bvh"]

POSITION, ROTATION = 0, 1
CHANNELS = {
    f"{axis}{kind}": (code, a) for code, kind in enumerate(("position", "rotation")) for a, axis in enumerate("xyz")
}
_WORD = re.compile(rb"\S")
_GRAMMAR = (
    "a BVH file is HIERARCHY, ROOT name { OFFSET x y z CHANNELS n ... JOINT ... End Site { OFFSET x y z } }, "
    "then MOTION, Frames: F, Frame Time: T and F lines of numbers"
)


@dataclass(frozen=True)
class Motion:
    """A BVH file as read, every array in file order (End Sites included, parents before children).

    Attributes
    ----------
    path : the file
    names : tuple of str, one per node; an End Site is named ``<parent>_end``
    parent : (N,) int64, file index of the parent, -1 for a root
    depth : (N,) int64, 0 for a root
    offset : (N, 3) float64, OFFSET: the rest translation from the parent
    end_site : (N,) bool
    channel_node, channel_kind, channel_axis : (C,) int64, per column of a frame line: the node it
        animates, POSITION or ROTATION, and the axis (0, 1, 2 for X, Y, Z)
    frames : (F, C) float64, the frame table (angles in degrees, as in the file)
    frame_time : float, seconds per frame
    """

    path: str
    names: tuple[str, ...]
    parent: np.ndarray
    depth: np.ndarray
    offset: np.ndarray
    end_site: np.ndarray
    channel_node: np.ndarray
    channel_kind: np.ndarray
    channel_axis: np.ndarray
    frames: np.ndarray
    frame_time: float

    @property
    def frame_count(self) -> int:
        return int(self.frames.shape[0])


class _Lines:
    """The file's lines, read one non-blank line at a time (runs of blank lines skipped in one step)."""

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.pos = 0  # offset of the first byte not read
        self.number = 0  # the line last read (1-based); lines before ``pos``

    def next(self) -> tuple[list[str], str] | None:
        """The next non-blank line's words and text, or None at the end of the file."""
        found = _WORD.search(self.data, self.pos)
        if found is None:
            self.number += self.data.count(b"\n", self.pos)
            self.pos = len(self.data)
            return None
        start = found.start()
        self.number += self.data.count(b"\n", self.pos, start) + 1
        end = self.data.find(b"\n", start)
        end = len(self.data) if end < 0 else end
        text = self.data[start:end].decode("utf-8", "replace").strip().lstrip("\ufeff")
        self.pos = end + 1
        return text.split(), text


class _Tree:
    """The hierarchy as it is read."""

    def __init__(self, path: str, limits: Limits) -> None:
        self.path, self.limits = path, limits
        self.names: list[str] = []
        self.parent: list[int] = []
        self.depth: list[int] = []
        self.offset: list[tuple[float, float, float] | None] = []
        self.end_site: list[bool] = []
        self.opened: list[int] = []  # the line each node's block starts on
        self.channels: list[list[tuple[int, int]] | None] = []

    def add(self, name: str, parent: int, end_site: bool, line: int) -> int:
        check_limit(self.limits, "max_nodes", len(self.names) + 1, self.path, f"line {line}", "joints and End Sites")
        self.names.append(name)
        self.parent.append(parent)
        self.depth.append(0 if parent < 0 else self.depth[parent] + 1)
        self.offset.append(None)
        self.end_site.append(end_site)
        self.opened.append(line)
        self.channels.append(None)
        return len(self.names) - 1


def read_bvh(path: str, limits: Limits) -> Motion:
    """Read and check the BVH file ``path``.

    Raises
    ------
    BvhLoadError
        Not BVH, malformed (the message names the line and what is wrong) or truncated.
    InputFileError, ResourceLimitError
        Not a regular file (a FIFO, a folder); more joints (``max_nodes``), frames
        (``max_keyframes``), keys (``max_animation_keys``) or bytes (``max_file_bytes``) than the limits.
    """
    data = read_regular(path, limits, shown=path)
    lines = _Lines(data)
    first = lines.next()
    if first is None or first[0][0].upper() != "HIERARCHY":
        raise BvhLoadError(path, lines.number or None, f"does not start with HIERARCHY: not a BVH file ({_GRAMMAR})")
    tree = _Tree(path, limits)
    _hierarchy(lines, tree)
    count, frame_time = _motion_header(lines, path, limits, tree)
    nodes = [(i, kind, axis) for i, chans in enumerate(tree.channels) for kind, axis in chans or ()]
    columns = np.array(nodes, dtype=np.int64).reshape(-1, 3)
    frames = _frame_table(data, lines, count, len(columns), path)
    names = [f"{tree.names[p]}_end" if end else name for name, p, end in zip(tree.names, tree.parent, tree.end_site)]
    return Motion(
        path=path,
        names=tuple(names),
        parent=frozen_array(np.array(tree.parent, dtype=np.int64)),
        depth=frozen_array(np.array(tree.depth, dtype=np.int64)),
        offset=frozen_array(np.array(tree.offset, dtype=np.float64).reshape(-1, 3)),
        end_site=frozen_array(np.array(tree.end_site, dtype=bool)),
        channel_node=frozen_array(columns[:, 0]),
        channel_kind=frozen_array(columns[:, 1]),
        channel_axis=frozen_array(columns[:, 2]),
        frames=frozen_array(frames),
        frame_time=frame_time,
    )


def _hierarchy(lines: _Lines, tree: _Tree) -> None:
    """Read ROOT blocks up to MOTION into ``tree``."""
    path = tree.path
    stack: list[int] = []  # open blocks, innermost last
    waiting: int | None = None  # a node whose '{' has not come yet
    while True:
        read = lines.next()
        if read is None:
            inside = stack[-1] if stack else waiting
            where = f"inside {_label(tree, inside)}" if inside is not None else "before MOTION"
            raise BvhLoadError(path, lines.number, f"the file ends {where}: it is truncated")
        words, text = read
        keyword = words[0].upper()
        if waiting is not None and keyword != "{":
            raise BvhLoadError(path, lines.number, f"expected '{{' to open {_label(tree, waiting)}, found {words[0]!r}")
        if keyword in ("ROOT", "JOINT", "END"):
            name = text.split(None, 1)[1].strip() if len(words) > 1 else ""
            opens = name.endswith("{")
            name = name[:-1].strip() if opens else name
            if keyword == "END":
                if name.upper() != "SITE":
                    raise BvhLoadError(path, lines.number, f"expected 'End Site', found {text!r}")
                if not stack:
                    raise BvhLoadError(path, lines.number, "End Site outside any joint")
                if tree.end_site[stack[-1]]:
                    raise BvhLoadError(path, lines.number, "an End Site cannot hold anything but its OFFSET")
            elif not name:
                raise BvhLoadError(path, lines.number, f"{words[0]} without a name")
            elif keyword == "ROOT" and stack:
                raise BvhLoadError(path, lines.number, f"ROOT {name!r} inside {_label(tree, stack[-1])}; write JOINT")
            elif keyword == "JOINT" and not stack:
                raise BvhLoadError(path, lines.number, f"JOINT {name!r} outside any ROOT")
            elif keyword == "JOINT" and tree.end_site[stack[-1]]:
                raise BvhLoadError(path, lines.number, "an End Site cannot hold anything but its OFFSET")
            node = tree.add(name, stack[-1] if stack else -1, keyword == "END", lines.number)
            if opens:
                stack.append(node)
            else:
                waiting = node
        elif all(word == "{" for word in words):
            if waiting is None or len(words) > 1:
                raise BvhLoadError(path, lines.number, "'{' that opens no ROOT, JOINT or End Site")
            stack.append(waiting)
            waiting = None
        elif all(word == "}" for word in words):
            for _ in words:
                if not stack:
                    raise BvhLoadError(path, lines.number, "'}' that closes nothing")
                _close(tree, stack.pop(), lines.number)
        elif keyword == "OFFSET":
            node = _inside(tree, stack, lines, "OFFSET")
            if tree.offset[node] is not None:
                raise BvhLoadError(path, lines.number, f"a second OFFSET in {_label(tree, node)}")
            if len(words) != 4:
                raise BvhLoadError(path, lines.number, f"OFFSET needs 3 numbers, found {len(words) - 1}")
            x, y, z = (_number(word, path, lines.number) for word in words[1:])
            tree.offset[node] = (x, y, z)
        elif keyword == "CHANNELS":
            node = _inside(tree, stack, lines, "CHANNELS")
            tree.channels[node] = _channels(words, tree, node, lines.number)
        elif keyword == "MOTION":
            if stack:
                raise BvhLoadError(path, lines.number, f"MOTION before {_label(tree, stack[-1])} is closed with '}}'")
            if not tree.names:
                raise BvhLoadError(path, lines.number, "the hierarchy has no ROOT")
            return
        elif keyword == "HIERARCHY":
            raise BvhLoadError(path, lines.number, "a second HIERARCHY")
        else:
            raise BvhLoadError(path, lines.number, f"unexpected {words[0]!r} ({_GRAMMAR})")


def _label(tree: _Tree, node: int) -> str:
    if tree.end_site[node]:
        return f"the End Site of {tree.names[tree.parent[node]]!r} (line {tree.opened[node]})"
    kind = "ROOT" if tree.parent[node] < 0 else "JOINT"
    return f"{kind} {tree.names[node]!r} (line {tree.opened[node]})"


def _inside(tree: _Tree, stack: list[int], lines: _Lines, keyword: str) -> int:
    if not stack:
        raise BvhLoadError(tree.path, lines.number, f"{keyword} outside any ROOT, JOINT or End Site block")
    if keyword == "CHANNELS" and tree.end_site[stack[-1]]:
        raise BvhLoadError(tree.path, lines.number, "an End Site has no CHANNELS")
    return stack[-1]


def _close(tree: _Tree, node: int, line: int) -> None:
    if tree.offset[node] is None:
        raise BvhLoadError(tree.path, line, f"{_label(tree, node)} is closed without an OFFSET")
    if not tree.end_site[node] and tree.channels[node] is None:
        raise BvhLoadError(tree.path, line, f"{_label(tree, node)} is closed without CHANNELS")


def _channels(words: list[str], tree: _Tree, node: int, line: int) -> list[tuple[int, int]]:
    path = tree.path
    if tree.channels[node] is not None:
        raise BvhLoadError(path, line, f"a second CHANNELS in {_label(tree, node)}")
    count = whole_number(words[1]) if len(words) >= 2 else None
    if count is None:
        raise BvhLoadError(
            path, line, f"CHANNELS needs a count, then that many channel names; found {' '.join(words)!r}"
        )
    names = words[2:]
    if count != len(names):
        raise BvhLoadError(path, line, f"CHANNELS says {count} but names {len(names)}")
    unknown = [name for name in names if name.lower() not in CHANNELS]
    if unknown:
        raise BvhLoadError(
            path, line, f"unknown channel {unknown[0]!r}; channels are X/Y/Z followed by position or rotation"
        )
    found = [CHANNELS[name.lower()] for name in names]
    if len(set(found)) < len(found):
        raise BvhLoadError(path, line, f"a channel is listed twice in {' '.join(names)!r}")
    return found


def _number(word: str, path: str, line: int) -> float:
    try:
        value = float(word)
    except ValueError:
        raise BvhLoadError(path, line, f"{word!r} is not a number") from None
    if not math.isfinite(value):
        raise BvhLoadError(path, line, f"{word!r} is not a finite number")
    return value


def _motion_header(lines: _Lines, path: str, limits: Limits, tree: _Tree) -> tuple[int, float]:
    """``Frames: F`` and ``Frame Time: T``, after MOTION."""
    read = lines.next()
    words = read[0] if read is not None else []
    count = whole_number(words[1]) if len(words) == 2 and words[0].lower() == "frames:" else None
    if count is None:
        raise BvhLoadError(path, lines.number, f"expected 'Frames: F' after MOTION, found {' '.join(words)!r}")
    check_limit(limits, "max_keyframes", count, path, f"line {lines.number}", "frames")
    animated = sum(1 for chans in tree.channels for kind in {k for k, _ in chans or ()})
    check_limit(limits, "max_animation_keys", count * animated, path, f"line {lines.number}", "keys")
    read = lines.next()
    words = read[0] if read is not None else []
    if len(words) != 3 or [w.lower() for w in words[:2]] != ["frame", "time:"]:
        raise BvhLoadError(path, lines.number, f"expected 'Frame Time: T' after Frames, found {' '.join(words)!r}")
    frame_time = _number(words[2], path, lines.number)
    if frame_time <= 0.0:
        raise BvhLoadError(path, lines.number, f"Frame Time must be more than 0 seconds, got {words[2]}")
    return count, frame_time


def _frame_table(data: bytes, lines: _Lines, count: int, width: int, path: str) -> np.ndarray:
    """The (count, width) frame table after the ``Frame Time`` line, parsed by numpy in one pass."""
    start = min(lines.pos, len(data))
    if _WORD.search(data, start) is None:  # nothing but blank lines: right when there is nothing to read
        if count == 0 or width == 0:
            return np.zeros((count, width))
    elif count and width:
        try:
            table = np.loadtxt(io.BytesIO(memoryview(data)[start:]), dtype=np.float64, comments=None, ndmin=2)
        except ValueError:
            table = None
        if table is not None and table.shape == (count, width) and np.isfinite(table).all():
            return table
    _diagnose(lines, count, width, path)
    raise BvhLoadError(path, None, "the frame table cannot be read")  # pragma: no cover - _diagnose raises


def _diagnose(lines: _Lines, count: int, width: int, path: str) -> None:
    """Read the frame table line by line and raise at the first wrong line."""
    seen = 0
    while (read := lines.next()) is not None:
        words, _ = read
        if seen == count:
            raise BvhLoadError(path, lines.number, f"more frame lines than 'Frames: {count}' says")
        if len(words) != width:
            raise BvhLoadError(
                path, lines.number, f"{len(words)} values, but the hierarchy's CHANNELS make {width} per frame"
            )
        for word in words:
            _number(word, path, lines.number)
        seen += 1
    if seen < count:
        raise BvhLoadError(
            path, lines.number, f"the file ends after {seen} of its {count} frames ('Frames: {count}'): it is truncated"
        )
