"""Radiance RGBE (``.hdr``) decoding: header, flat and run-length scanlines, RGBE to float.

Greg Ward's format: a text header (``#?RADIANCE`` or ``#?RGBE``, ``FORMAT=32-bit_rle_rgbe``, a
blank line), a resolution line (``-Y H +X W``: rows top to bottom), then one record per scanline.
A scanline is flat (4 bytes per pixel) or, when it starts with 2, 2 and its width, "new" RLE: each
of the 4 channels in turn as runs (a count byte above 128 repeats the next byte count - 128 times,
else that many literal bytes follow). The run headers chain, so the scan over them is sequential;
each run is copied with one slice and the float conversion is one numpy pass over the image.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import BinaryIO

import numpy as np

from skinrender.errors import EnvironmentFileError

_MAX_HEADER = 64 * 1024  # bytes of header text before the resolution line
_MAX_RESOLUTION_LINE = 64  # "-Y 16384 +X 32768" and room to spare


def read_rgbe(stream: BinaryIO, name: str, check_size: Callable[[int, int], None]) -> np.ndarray:
    """(H, W, 3) float32 linear radiance of a Radiance file, row 0 at the top.

    The header is read first and ``check_size(width, height)`` may refuse the size it declares
    before anything else is read; then at most as many bytes as that many scanlines can take.
    """
    data = stream.read(_MAX_HEADER + _MAX_RESOLUTION_LINE)
    if not data.startswith((b"#?RADIANCE", b"#?RGBE")):
        raise EnvironmentFileError(name, f"not a Radiance HDR file (first bytes {data[:10]!r}; expected '#?RADIANCE')")
    end = data.find(b"\n\n", 0, _MAX_HEADER)
    if end < 0:
        raise EnvironmentFileError(name, "the Radiance header does not end (no blank line in the first 64 KiB)")
    for line in data[:end].split(b"\n")[1:]:
        if line.startswith(b"FORMAT=") and line.strip() != b"FORMAT=32-bit_rle_rgbe":
            raise EnvironmentFileError(
                name, f"pixel format {line[7:].decode(errors='replace')!r}; only 32-bit_rle_rgbe is read"
            )
    line_end = data.find(b"\n", end + 2)
    resolution = data[end + 2 : line_end if line_end >= 0 else len(data)].split()
    if len(resolution) != 4 or resolution[0] not in (b"-Y", b"+Y") or resolution[2] != b"+X":
        raise EnvironmentFileError(
            name, f"resolution line {b' '.join(resolution)!r} not understood; expected '-Y H +X W'"
        )
    try:
        height, width = int(resolution[1]), int(resolution[3])
    except ValueError:
        raise EnvironmentFileError(name, f"resolution line {b' '.join(resolution)!r} not understood") from None
    check_size(width, height)
    start = line_end + 1 if line_end >= 0 else len(data)
    # The most the scanlines can take: flat 4 bytes a pixel, or RLE's 4-byte start and, per
    # channel, a count byte for every 128 literals. Bytes past that are never read.
    most = height * (4 * width + 4 * -(-width // 128) + 4)
    data += stream.read(max(0, start + most - len(data)))
    rgbe = _scanlines(np.frombuffer(data, dtype=np.uint8), start, height, width, name)
    if resolution[0] == b"+Y":
        rgbe = rgbe[::-1]  # rows stored bottom to top
    exponent = rgbe[..., 3:4].astype(np.int32)
    scale = np.where(exponent > 0, np.ldexp(np.float32(1.0), exponent - (128 + 8)), 0.0).astype(np.float32)
    return rgbe[..., :3].astype(np.float32) * scale


def _scanlines(data: np.ndarray, offset: int, height: int, width: int, name: str) -> np.ndarray:
    """(H, W, 4) uint8 RGBE pixels decoded from ``data[offset:]``."""
    out = np.empty((height, width, 4), dtype=np.uint8)
    size = len(data)
    for row in range(height):
        rle = 8 <= width < 32768 and offset + 4 <= size and data[offset] == 2 and data[offset + 1] == 2
        if rle and (int(data[offset + 2]) << 8 | int(data[offset + 3])) == width:
            offset = _rle_scanline(data, offset + 4, out[row], name, row)
            continue
        if offset + 4 * width > size:
            raise EnvironmentFileError(name, f"truncated: scanline {row} of {height} ends past the end of the file")
        out[row] = data[offset : offset + 4 * width].reshape(width, 4)
        offset += 4 * width
    return out


def _rle_scanline(data: np.ndarray, offset: int, row: np.ndarray, name: str, index: int) -> int:
    """Decode one new-RLE scanline into ``row`` (W, 4); returns the offset after it."""
    width = len(row)
    size = len(data)
    counts = data[offset : offset + 8 * width + 8].tobytes()  # ints by index, far faster than numpy scalars
    base = offset
    for channel in range(4):
        target = row[:, channel]
        x = 0
        while x < width:
            if offset >= size:
                raise EnvironmentFileError(
                    name, f"truncated: run-length scanline {index} ends past the end of the file"
                )
            count = counts[offset - base]
            if count > 128:
                count -= 128
                if x + count > width or offset + 1 >= size:
                    raise EnvironmentFileError(
                        name, f"corrupt run-length data in scanline {index} (a run overflows it)"
                    )
                target[x : x + count] = data[offset + 1]
                offset += 2
            else:
                if count == 0 or x + count > width or offset + 1 + count > size:
                    raise EnvironmentFileError(name, f"corrupt run-length data in scanline {index} (bad literal count)")
                target[x : x + count] = data[offset + 1 : offset + 1 + count]
                offset += 1 + count
            x += count
    return offset
