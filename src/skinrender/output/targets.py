"""Where frames go: ``--out`` parsed into a :class:`Target`, and the existing-output policy.

Rules of :func:`parse_target` (checked in this order):

- ``frames/`` (trailing separator), an existing directory, or a path without an extension:
  a PNG sequence ``frames/frame_0000.png``, ``frame_0001.png``, ...
- a pattern in the file name, ``%d`` / ``%04d`` or a run of ``#`` (``####`` = 4 digits, zero
  padded), with a ``.png`` or ``.exr`` extension: that sequence (``frames/%04d.exr``).
- ``.png`` / ``.exr`` without a pattern: a single image at exactly that path when the render has
  one frame (``frame_count=1``); otherwise a numbered sequence beside it, ``out.png`` ->
  ``out_0000.png``, ``out_0001.png``, ... (so a multi-frame render never overwrites one file).
- ``.mp4`` / ``.webm`` / ``.gif`` / ``.mov``: a video file.

Frame numbers in file names are the frame's index in the whole render (``--frame-range 10-19``
writes ``frame_0010.png`` to ``frame_0019.png``).
"""

from __future__ import annotations

import os
import re
from collections.abc import Collection, Iterator, Sequence
from dataclasses import dataclass

from skinrender.errors import OptionError, OutputExistsError

__all__ = ["IMAGE_FORMATS", "VIDEO_FORMATS", "Target", "parse_target", "plan_outputs"]

IMAGE_FORMATS = ("png", "exr")
VIDEO_FORMATS = ("mp4", "webm", "gif", "mov")
DEFAULT_FRAME_NAME = "frame_%04d.png"

_PRINTF = re.compile(r"%(0?)(\d*)d")
_HASHES = re.compile(r"#+")


@dataclass(frozen=True)
class Target:
    """A parsed ``--out``.

    Attributes
    ----------
    kind : "images" or "video"
    format : "png", "exr", "mp4", "webm", "gif" or "mov"
    path : str
        The video file, or a display form of the sequence (``frames/frame_%04d.png``).
    """

    kind: str
    format: str
    path: str
    _prefix: str = ""
    _suffix: str = ""
    _digits: int = 0  # zero-pad width of the frame number; 0 = no padding
    _single: bool = False  # one image at ``path`` whatever the index

    @property
    def folder(self) -> str:
        """The directory the output files go in (``"."`` for the current one)."""
        return os.path.dirname(self.path) or "."

    def frame_path(self, index: int) -> str:
        """The file of frame ``index`` of an image sequence."""
        if self.kind != "images":
            raise ValueError(f"{self.path} is a video; it has no per-frame files")
        if self._single:
            return self.path
        return f"{self._prefix}{index:0{max(self._digits, 1)}d}{self._suffix}"


def _unknown_format(path: str, ext: str) -> OptionError:
    formats = ", ".join(f".{f}" for f in IMAGE_FORMATS + VIDEO_FORMATS)
    return OptionError(
        f"--out {path}: cannot write {ext!r} files; skinrender writes {formats}, "
        "or an image sequence (a folder, or a pattern such as frames/%04d.png or frames/####.exr)"
    )


def _sequence(path: str, fmt: str, start: int, end: int, digits: int) -> Target:
    """An image sequence whose frame number replaces ``path[start:end]``."""
    return Target("images", fmt, path, _prefix=path[:start], _suffix=path[end:], _digits=digits)


def parse_target(path: str, frame_count: int | None = None) -> Target:
    """Parse an ``--out`` value (rules in the module docstring).

    Parameters
    ----------
    path : str
        As the user typed it; messages and file names keep its spelling.
    frame_count : int, optional
        Frames in the whole render. Only decides whether a plain ``out.png`` is one image
        (``1``) or a numbered sequence (anything else, also when unknown).

    Raises
    ------
    OptionError
        Unknown extension, a pattern in a folder name, more than one pattern, or a pattern
        without ``.png`` / ``.exr``.
    """
    if not path:
        raise OptionError("--out is empty; give a folder, an image pattern or a video file")
    folder, name = os.path.split(path)
    if name == "" or os.path.isdir(path):
        return parse_target(os.path.join(path, DEFAULT_FRAME_NAME))
    for pattern in (_PRINTF, _HASHES):
        if pattern.search(folder):
            raise OptionError(f"--out {path}: the frame number pattern must be in the file name, not the folder")
    matches = list(_PRINTF.finditer(name)) + list(_HASHES.finditer(name))
    stem, dot_ext = os.path.splitext(name)
    ext = dot_ext[1:].lower()
    if len(matches) > 1:
        raise OptionError(f"--out {path}: more than one frame number pattern in the file name")
    if matches:
        if ext not in IMAGE_FORMATS:
            shown = dot_ext or "no extension"
            raise OptionError(f"--out {path}: an image pattern needs .png or .exr ({shown} given)")
        match = matches[0]
        offset = len(path) - len(name)
        digits = len(match.group(0)) if match.re is _HASHES else int(match.group(2) or 0)
        return _sequence(path, ext, offset + match.start(), offset + match.end(), digits)
    if not dot_ext:
        return parse_target(os.path.join(path, DEFAULT_FRAME_NAME))
    if ext in VIDEO_FORMATS:
        return Target("video", ext, path)
    if ext in IMAGE_FORMATS:
        if frame_count == 1:
            return Target("images", ext, path, _single=True)
        numbered = os.path.join(folder, f"{stem}_%04d{dot_ext}")
        start = len(numbered) - len(dot_ext) - len("%04d")
        return _sequence(numbered, ext, start, start + len("%04d"), 4)
    raise _unknown_format(path, dot_ext)


def plan_outputs(target: Target, frame_indices: Sequence[int], policy: str) -> Collection[int]:
    """Decide which frames to render given the files already there (the writer creates the folder).

    Parameters
    ----------
    target : Target
    frame_indices : sequence of int
        The frames this run would render (a ``range``: nothing is made per frame, so a sequence
        of millions of frames is planned at once; the folder is listed once).
    policy : "refuse", "overwrite" or "skip"
        refuse: any existing output raises and nothing is touched. overwrite: render all.
        skip: leave finished frame files (or an existing complete video) alone and render the
        rest; a frame file that is not whole (0 bytes, cut short) and a video that holds fewer
        frames than this render writes (an interrupted one) are rendered again, and the writer
        replaces them (:mod:`skinrender.output.completeness`).

    Returns
    -------
    collection of int
        The frames to render, in the given order (empty for a complete video under "skip").

    Raises
    ------
    OutputExistsError
        policy "refuse" and outputs exist; names how many, the first, and both flags.
    InputFileError
        policy "skip" and something that is not a regular file (a FIFO, a folder) is at an output's name.
    """
    if policy not in ("refuse", "overwrite", "skip"):
        raise ValueError(f"policy must be 'refuse', 'overwrite' or 'skip', got {policy!r}")
    folder = target.folder
    present = set(os.listdir(folder)) if os.path.isdir(folder) else set()
    todo: Collection[int] = frame_indices
    if target.kind == "video":
        exists = os.path.basename(target.path) in present
        if exists and policy == "refuse":
            raise OutputExistsError(
                f"{target.path} exists; use --overwrite to replace it or --skip-existing to keep it"
            )
        if exists and policy == "skip":
            from skinrender.output.completeness import video_is_complete

            if video_is_complete(target.path, len(frame_indices)):
                todo = []
    else:
        existing = _existing_frames(target, frame_indices, present)
        if existing and policy == "refuse":
            raise OutputExistsError(
                f"{len(existing)} of {len(frame_indices)} output files exist (first: {target.frame_path(existing[0])}); "
                "use --overwrite to replace them or --skip-existing to render only the missing frames"
            )
        if existing and policy == "skip":
            todo = _Without(frame_indices, frozenset(_finished_frames(target, existing)))
    return todo


def _existing_frames(target: Target, frames: Sequence[int], present: set[str]) -> list[int]:
    """The frames (sorted) whose files are in ``present``: by parsing the files' names when
    they are fewer than the frames, so the work is bounded by the smaller of the two."""
    if target._single or len(present) >= len(frames):
        return sorted(i for i in frames if os.path.basename(target.frame_path(i)) in present)
    head, tail = os.path.basename(target._prefix), target._suffix
    found = []
    for name in present:
        digits = name[len(head) : len(name) - len(tail)]
        if name.startswith(head) and name.endswith(tail) and digits.isdigit():
            index = int(digits)
            if index in frames and os.path.basename(target.frame_path(index)) == name:
                found.append(index)
    return sorted(found)


def _finished_frames(target: Target, existing: list[int]) -> list[int]:
    """The frames of ``existing`` whose files are whole (a few bytes read from each, no decoding)."""
    from skinrender.output.completeness import frame_is_finished

    return [i for i in existing if frame_is_finished(target.frame_path(i), target.format)]


class _Without(Collection[int]):
    """``frames`` without ``skipped``, in order, computed as it is read (resuming a long sequence)."""

    def __init__(self, frames: Sequence[int], skipped: frozenset[int]) -> None:
        self._frames, self._skipped = frames, skipped
        self._length = len(frames) - sum(1 for i in skipped if i in frames)

    def __len__(self) -> int:
        return self._length

    def __iter__(self) -> Iterator[int]:
        return (i for i in self._frames if i not in self._skipped)

    def __contains__(self, index: object) -> bool:
        return index in self._frames and index not in self._skipped
