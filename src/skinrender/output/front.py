"""The frame that stands for an output, recorded inside it: a turntable's front, or the frame
``--thumbnail-time`` names.

A turntable of the auto camera starts at its ``--view`` (by default 30 degrees round from the
front), so its first frame does not face the viewer. The frame whose camera looks most nearly at
the model's front, or the one nearest ``--thumbnail-time`` where it is given
(:func:`skinrender.camera.marked_frame`), is recorded inside the files themselves, no sidecar to
lose, for ``skinrender sheet`` to show (:mod:`skinrender.review.items`):

- a video (mp4, mov, webm): ``front=K`` in its comment, ``skinrender frames=12 front=11``, K its
  place in the file, 0 for its first frame (:func:`~skinrender.output.completeness.frames_comment`);
  a GIF has no comment and records nothing.
- a PNG frame: the tEXt chunk ``skinrender``, ``front=N``, N the number in the file name of the
  frame that faces the front (``--first-number`` included).
- an EXR frame: the int attribute ``frontFrame``, N as for PNG (the number of that frame's own
  ``frame`` attribute).

Every frame of a sequence records the same N, found over the whole sequence, so the chunks of a
farm render agree and any one frame tells. Other cameras, without ``--thumbnail-time``, record
nothing: a reader then shows the first frame. The marks change no pixel (``skinrender diff`` and
golden tests compare pixels).
"""

from __future__ import annotations

import re
import struct
import zlib

from skinrender.output.completeness import parse_exr_header

__all__ = ["EXR_ATTRIBUTE", "HEAD_BYTES", "PNG_KEYWORD", "exr_attributes", "png_text", "recorded_front"]

PNG_KEYWORD = "skinrender"
EXR_ATTRIBUTE = "frontFrame"
HEAD_BYTES = 64 * 1024  # read of a frame's start for its mark: skinrender writes it in the first few hundred bytes
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_EXR_MAGIC = b"\x76\x2f\x31\x01"
_FRONT = re.compile(rb"(?:^| )front=(\d{1,18})(?: |$)")  # bounded: a number, not a denial of service


def png_text(number: int) -> dict[str, str]:
    """The tEXt chunk of a PNG frame whose sequence faces the front at the frame numbered ``number``."""
    return {PNG_KEYWORD: f"front={number}"}


def exr_attributes(number: int) -> dict[str, int]:
    """The header attribute of an EXR frame whose sequence faces the front at the frame numbered ``number``."""
    return {EXR_ATTRIBUTE: int(number)}


def recorded_front(head: bytes) -> int | None:
    """The number of the frame facing the front that a PNG or EXR frame records in ``head``, its
    first bytes (HEAD_BYTES of them will do); None where it records none: another camera, another
    program's file, or one that does not parse."""
    if head.startswith(_PNG_SIGNATURE):
        return _png_front(head)
    if head.startswith(_EXR_MAGIC):
        parsed = parse_exr_header(head, 8)
        value = None if parsed is None else parsed[1].get(EXR_ATTRIBUTE)
        return None if value is None or len(value) != 4 else int.from_bytes(value, "little", signed=True)
    return None


def _png_front(data: bytes) -> int | None:
    """The ``skinrender`` tEXt chunk's front, read from the chunks before the pixels; a chunk whose
    CRC does not match is not read."""
    at = len(_PNG_SIGNATURE)
    while at + 12 <= len(data):
        (length,) = struct.unpack_from(">I", data, at)
        kind, body = data[at + 4 : at + 8], data[at + 8 : at + 8 + length]
        if kind in (b"IDAT", b"IEND") or at + 12 + length > len(data):
            return None
        (crc,) = struct.unpack_from(">I", data, at + 8 + length)
        keyword, _, text = body.partition(b"\x00")
        if kind == b"tEXt" and keyword == PNG_KEYWORD.encode() and zlib.crc32(kind + body) == crc:
            found = _FRONT.search(text)
            return None if found is None else int(found.group(1))
        at += 12 + length
    return None
