"""Where frames go: ``--out`` parsed into a :class:`Target`, and the existing-output policy.

Rules of :func:`parse_target` (checked in this order):

- ``frames/`` (trailing separator), an existing directory, or a path without an extension:
  a PNG sequence ``frames/frame_0000.png``, ``frame_0001.png``, ...
- ``.mp4`` / ``.webm`` / ``.gif`` / ``.mov``: a video file.
- ``.png`` / ``.exr`` with a pattern in the file name, ``%d`` / ``%04d`` or a run of ``#``
  (``####`` = 4 digits, zero padded): that sequence (``frames/%04d.exr``).
- ``.png`` / ``.exr`` without a pattern: a single image at exactly that path when the render has
  one frame (``frame_count=1``); otherwise a numbered sequence beside it, ``out.png`` ->
  ``out_0000.png``, ``out_0001.png``, ... (so a multi-frame render never overwrites one file).

Only an image file name (the last part of the path, ending ``.png`` or ``.exr``) can hold a
frame pattern; everywhere else ``#`` and ``%`` are ordinary characters: a folder ``proj#2/``,
a video ``take#1.mp4``, ``frames/50%/``. In an image file name ``%`` escapes: ``%%`` is a
literal ``%`` and ``%#`` a literal ``#`` (``shot%#1_####.png`` writes ``shot#1_0000.png``;
``100%%_%02d.png`` writes ``100%_00.png``); a ``%`` before anything else is itself. One pattern
at most per name.

Frame numbers in file names are the frame's index in the whole render plus ``first_number``
(``--first-number``, 0 by default): ``--frame-range 10-19`` writes ``frame_0010.png`` to
``frame_0019.png``, and with ``--first-number 1001`` ``frame_1011.png`` to ``frame_1020.png``
(the film convention). A number wider than the pattern's padding keeps all its digits. Frame
ranges, locks and resuming all count render frames from 0; only the names are shifted.
"""

from __future__ import annotations

import os
import re
from collections.abc import Collection, Iterator, Sequence
from dataclasses import dataclass

from skinrender.errors import OptionError, OutputExistsError
from skinrender.options import whole_number

__all__ = ["IMAGE_FORMATS", "VIDEO_FORMATS", "Target", "parse_target", "plan_outputs"]

IMAGE_FORMATS = ("png", "exr")
VIDEO_FORMATS = ("mp4", "webm", "gif", "mov")
DEFAULT_FRAME_NAME = "frame_%04d.png"

# Scanned left to right, so "%%d" is a literal "%" then "d", and "%###" a literal "#" then "##".
_IMAGE_NAME_TOKENS = re.compile(r"%(?P<escaped>[%#])|%0?(?P<width>\d*)d|(?P<hashes>#+)")


@dataclass(frozen=True)
class Target:
    """A parsed ``--out``.

    Attributes
    ----------
    kind : "images" or "video"
    format : "png", "exr", "mp4", "webm", "gif" or "mov"
    path : str
        The video file, or a display form of the sequence (``frames/frame_%04d.png``).
    first : int
        The number frame 0 has on disk (``--first-number``): in file names and EXR headers; 0
        for a video.
    """

    kind: str
    format: str
    path: str
    first: int = 0
    _prefix: str = ""
    _suffix: str = ""
    _digits: int = 0  # zero-pad width of the frame number; 0 = no padding
    _single: bool = False  # one image at ``path`` whatever the index

    @property
    def folder(self) -> str:
        """The directory the output files go in (``"."`` for the current one)."""
        return os.path.dirname(self.path) or "."

    def number(self, index: int) -> int:
        """The number frame ``index`` of the render has on disk (its file name, its EXR header)."""
        return self.first + index

    def frame_path(self, index: int) -> str:
        """The file of frame ``index`` of an image sequence."""
        if self.kind != "images":
            raise ValueError(f"{self.path} is a video; it has no per-frame files")
        if self._single:
            return self.path
        return f"{self._prefix}{self.number(index):0{max(self._digits, 1)}d}{self._suffix}"


def _unknown_format(path: str, ext: str) -> OptionError:
    formats = ", ".join(f".{f}" for f in IMAGE_FORMATS + VIDEO_FORMATS)
    return OptionError(
        f"--out {path}: cannot write {ext!r} files; skinrender writes {formats}, "
        "or an image sequence (a folder, or a pattern such as frames/%04d.png or frames/####.exr)"
    )


def _image_name(path: str, name: str) -> tuple[str, list[tuple[int, int, int]]]:
    """``name`` with its escapes resolved, and where its frame patterns are in that name:
    (start, end, zero-pad digits) each, the pattern itself kept at its place."""
    literal: list[str] = []
    patterns: list[tuple[int, int, int]] = []
    size = done = 0
    for match in _IMAGE_NAME_TOKENS.finditer(name):
        before = name[done : match.start()]
        literal.append(before)
        size += len(before)
        token = match.group("escaped") or match.group(0)
        if match.group("escaped") is None:
            digits = len(token) if match.group("hashes") else int(match.group("width") or 0)
            patterns.append((size, size + len(token), digits))
        literal.append(token)
        size += len(token)
        done = match.end()
    literal.append(name[done:])
    if len(patterns) > 1:
        raise OptionError(
            f"--out {path}: more than one frame number pattern in the file name "
            "(for a literal # or % in it, write %# or %%)"
        )
    return "".join(literal), patterns


def parse_target(path: str, frame_count: int | None = None, first_number: int = 0) -> Target:
    """Parse an ``--out`` value (rules in the module docstring).

    Parameters
    ----------
    path : str
        As the user typed it; messages and file names keep its spelling.
    frame_count : int, optional
        Frames in the whole render. Only decides whether a plain ``out.png`` is one image
        (``1``) or a numbered sequence (anything else, also when unknown).
    first_number : int
        The number of frame 0 on disk (``OutputSpec.first_number``): in file names, and in EXR
        headers (a single image's name has no number).

    Raises
    ------
    OptionError
        Unknown extension, more than one pattern in an image file name, or a ``first_number``
        other than 0 for a video (which has no frame files to number).
    """
    if not path:
        raise OptionError("--out is empty; give a folder, an image pattern or a video file")
    name = os.path.basename(path)
    if name == "" or os.path.isdir(path):
        return parse_target(os.path.join(path, DEFAULT_FRAME_NAME), first_number=first_number)
    stem, dot_ext = os.path.splitext(name)
    ext = dot_ext[1:].lower()
    if not dot_ext:
        return parse_target(os.path.join(path, DEFAULT_FRAME_NAME), first_number=first_number)
    if ext in VIDEO_FORMATS:
        if first_number:
            raise OptionError(
                f"applies only to image sequences; {path} is a video, which has no numbered frame files "
                "(leave it out, or set it to 0)",
                option="first_number",
                value=first_number,
            )
        return Target("video", ext, path)
    if ext not in IMAGE_FORMATS:
        raise _unknown_format(path, dot_ext)
    folder = path[: len(path) - len(name)]  # with its separator, as typed
    literal, patterns = _image_name(path, name)
    if patterns:
        start, end, digits = patterns[0]
        return Target(
            "images",
            ext,
            path,
            first=first_number,
            _prefix=folder + literal[:start],
            _suffix=literal[end:],
            _digits=digits,
        )
    if frame_count == 1:
        return Target("images", ext, folder + literal, first=first_number, _single=True)
    stem = literal[: len(literal) - len(dot_ext)]
    # Shown as a pattern: out.png of many frames is out_%04d.png.
    shown = folder + stem.replace("%", "%%").replace("#", "%#") + "_%04d" + dot_ext
    return Target("images", ext, shown, first=first_number, _prefix=f"{folder}{stem}_", _suffix=dot_ext, _digits=4)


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
        number = whole_number(digits) if name.startswith(head) and name.endswith(tail) else None
        if number is not None:
            index = number - target.first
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
