"""Whether an existing output is finished (what ``--skip-existing`` keeps and what it replaces).

An interrupted render still finishes its video, so that it plays up to the last frame written;
such a video must not pass for a finished one. Two marks make it recognisable, both inside the
file itself, so nothing can come apart from it (no sidecar to lose, copy or leave behind):

- mp4, mov and webm carry ``comment = "skinrender frames=N"``: N frames were meant to be written
  (what ``ffprobe -show_format`` or any player's info panel shows). A turntable's comment goes on
  ``front=K``, the frame facing the model's front (:mod:`skinrender.output.front`), which the
  frame count ignores: ``skinrender frames=12 front=11``.
- the number of frames the file really holds, counted by ffmpeg (a stream copy, no decoding).

A video is complete when the count equals the frames this render would write and, where the
comment is there, the comment too. GIF has no metadata to carry the comment; its count decides.
An unreadable file (killed mid-write, not a video) holds no frames: it is rendered again.

A frame file is finished when it is whole, checked cheaply (no decoding): a PNG starts with the
PNG signature and ends with its IEND chunk; an EXR starts with the EXR magic number, its header
parses and, for a scanline file (what skinrender writes), its last chunk lies within the file.

Every output is published by one rule (:func:`publish_policy`): under ``"skip"`` a finished
output is kept and an unfinished one is replaced, whoever made it. Anything at an output's name
that is not a regular file (a FIFO, a device, a folder) cannot be judged, so ``"skip"`` refuses it
(:class:`~skinrender.errors.InputFileError`, exit 2) rather than open it: a FIFO would block.
"""

from __future__ import annotations

import os
import re
import struct
import subprocess
from collections.abc import Callable
from typing import BinaryIO

from skinrender.errors import InputFileError, OutputError
from skinrender.inputs import descriptor_path, open_regular

__all__ = [
    "COMMENT_FORMATS",
    "PROBE_BASE_SECONDS",
    "frame_is_finished",
    "frames_comment",
    "parse_comment",
    "parse_exr_header",
    "publish_policy",
    "video_frames",
    "video_is_complete",
]

COMMENT_FORMATS = ("mp4", "mov", "webm")  # containers whose muxers write a comment tag
# Counting a video's frames is a stream copy that reads the file once (no decoding): far faster
# than 1 s per 16 MiB on any disk, so this only stops an ffmpeg that is stuck.
PROBE_BASE_SECONDS = 10.0
PROBE_SECONDS_PER_MIB = 1 / 16
_COMMENT = re.compile(
    r"^\s*comment\s*:\s*skinrender frames=(\d+)(?: front=(\d+))?\s*$", re.IGNORECASE | re.MULTILINE
)  # a comment of an older skinrender has no front
_COUNT = re.compile(r"frame=\s*(\d+)")

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PNG_IEND = b"\x00\x00\x00\x00IEND\xaeB`\x82"  # length 0, type, CRC: the last 12 bytes of a whole PNG
_EXR_MAGIC = b"\x76\x2f\x31\x01"
_EXR_HEADER_MOST = 1024**2  # a header larger than this (previews, ICC profiles ...) is not ours
_EXR_SPECIAL = 0x200 | 0x800 | 0x1000  # tiled, deep, multi-part: the header alone is checked
# Scan lines per chunk of each compression (OpenEXR's order: NONE, RLE, ZIPS, ZIP, PIZ, PXR24,
# B44, B44A, DWAA, DWAB); another compression is checked by its header alone.
_EXR_LINES = (1, 1, 1, 16, 32, 16, 32, 32, 32, 256)


def frames_comment(frames: int, front: int | None = None) -> str:
    """The comment recorded in a video meant to hold ``frames`` frames, whose frame ``front`` (0 is
    its first) faces the model's front, where it is known."""
    return f"skinrender frames={frames}" + ("" if front is None else f" front={front}")


def parse_comment(description: str) -> tuple[int | None, int | None]:
    """(frames meant, frame facing the front) of the comment in ffmpeg's description of a video
    (its log after ``-i``); None for what the comment does not say, or no comment of ours."""
    found = _COMMENT.search(description)
    if found is None:
        return None, None
    return int(found.group(1)), None if found.group(2) is None else int(found.group(2))


def publish_policy(existing: str, path: str, finished: Callable[[str], bool]) -> str:
    """The policy to publish ``path`` under (see :mod:`skinrender.atomic`): ``"skip"`` keeps an
    existing output only when ``finished(path)``; an unfinished one is replaced (``"overwrite"``).

    Raises
    ------
    InputFileError
        ``"skip"`` and something that is not a regular file is at ``path``.
    """
    if existing == "skip" and os.path.lexists(path) and not finished(path):
        return "overwrite"
    return existing


def _open_existing(path: str) -> BinaryIO | None:
    """The existing output at ``path`` opened for reading; None when there is none (a dangling
    link included: nothing finished is there)."""
    try:
        return open_regular(path)
    except InputFileError as exc:
        if not os.path.exists(path):
            return None
        what = exc.reason.split(";")[0]
        raise InputFileError(
            path,
            f"{what}, so --skip-existing cannot tell whether it is a finished output; "
            "remove it, or replace it with --overwrite",
        ) from None


def video_frames(path: str) -> tuple[int, int | None]:
    """(frames the file holds, frames its comment says it was meant to hold or None).

    Raises
    ------
    InputFileError
        ``path`` is not a regular file (see :func:`publish_policy`).
    OutputError
        ffmpeg did not finish counting within its time (``PROBE_BASE_SECONDS`` and an allowance
        per MiB of the file).
    """
    import imageio_ffmpeg

    file = _open_existing(path)
    if file is None:
        return 0, None
    with file:
        size = os.fstat(file.fileno()).st_size
        if size == 0:
            return 0, None
        seconds = PROBE_BASE_SECONDS + PROBE_SECONDS_PER_MIB * size / 1024**2
        command = [imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-nostdin", "-i", descriptor_path(file)]
        command += ["-map", "0:v:0", "-c", "copy", "-f", "null", "-"]
        try:
            result = subprocess.run(
                command,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                pass_fds=(file.fileno(),),
                timeout=seconds,
                check=False,
            )  # run() kills ffmpeg on the timeout and on any exception (Ctrl-C)
        except subprocess.TimeoutExpired:
            raise OutputError(
                f"cannot tell how many frames {path} holds: ffmpeg did not finish reading it within {seconds:.0f} s"
            ) from None
        except OSError as exc:
            raise OutputError(f"cannot tell how many frames {path} holds: ffmpeg: {exc.strerror or exc}") from exc
    log = result.stderr.decode("utf-8", "replace")
    counts = _COUNT.findall(log)
    held = int(counts[-1]) if result.returncode == 0 and counts else 0
    return held, parse_comment(log)[0]


def video_is_complete(path: str, frames: int) -> bool:
    """True when the video at ``path`` holds exactly the ``frames`` frames of this render."""
    held, meant = video_frames(path)
    return held == frames and meant in (None, frames)


def frame_is_finished(path: str, fmt: str) -> bool:
    """True when the ``fmt`` ("png" or "exr") file at ``path`` is whole (see the module docstring).

    Raises
    ------
    InputFileError
        ``path`` is not a regular file (see :func:`publish_policy`).
    """
    file = _open_existing(path)
    if file is None:
        return False
    with file:
        try:
            return _png_is_whole(file) if fmt == "png" else _exr_is_whole(file)
        except OSError:
            return False  # unreadable: not a frame this run can keep


def _png_is_whole(file: BinaryIO) -> bool:
    size = os.fstat(file.fileno()).st_size
    if size < len(_PNG_SIGNATURE) + len(_PNG_IEND) or file.read(len(_PNG_SIGNATURE)) != _PNG_SIGNATURE:
        return False
    file.seek(size - len(_PNG_IEND))
    return file.read(len(_PNG_IEND)) == _PNG_IEND


def _exr_is_whole(file: BinaryIO) -> bool:
    size = os.fstat(file.fileno()).st_size
    head = file.read(min(size, _EXR_HEADER_MOST))
    if len(head) < 8 or head[:4] != _EXR_MAGIC:
        return False
    flags = int.from_bytes(head[4:8], "little")
    attributes = parse_exr_header(head, 8)
    if attributes is None:
        return False
    end, values = attributes
    if flags & _EXR_SPECIAL or "dataWindow" not in values or "compression" not in values:
        return True
    compression = values["compression"][0] if values["compression"] else len(_EXR_LINES)
    if compression >= len(_EXR_LINES) or len(values["dataWindow"]) != 16:
        return True
    _, y_min, _, y_max = struct.unpack("<4i", values["dataWindow"])
    chunks = -(-(y_max - y_min + 1) // _EXR_LINES[compression])
    if chunks <= 0 or end + 8 * chunks > size:
        return False
    file.seek(end)
    table = file.read(8 * chunks)
    last = max(struct.unpack(f"<{chunks}Q", table))
    if last + 8 > size:
        return False
    file.seek(last)
    _, length = struct.unpack("<iI", file.read(8))
    return last + 8 + length <= size


def parse_exr_header(data: bytes, at: int) -> tuple[int, dict[str, bytes]] | None:
    """(offset just past the header, attribute name -> value bytes) of the single-part EXR header
    that starts at ``at`` of ``data`` (8: after the magic number and version), or None if it does
    not parse within ``data``."""
    values: dict[str, bytes] = {}
    while True:
        name_end = data.find(b"\x00", at)
        if name_end < 0:
            return None
        if name_end == at:  # the empty name that ends the header
            return at + 1, values
        type_end = data.find(b"\x00", name_end + 1)
        if type_end < 0 or type_end + 5 > len(data):
            return None
        length = int.from_bytes(data[type_end + 1 : type_end + 5], "little", signed=True)
        start = type_end + 5
        if length < 0 or start + length > len(data):
            return None
        values[data[at:name_end].decode("latin-1")] = data[start : start + length]
        at = start + length
