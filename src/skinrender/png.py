"""PNG encoding with numpy + zlib (8-bit RGBA or RGB, tagged sRGB, optional tEXt): every PNG skinrender writes.

Why not Pillow: Pillow tries all five PNG filters per row (adaptive filtering), which costs more
than the compression. Renders are smooth shading over flat backgrounds, where the "Up" filter
alone compresses as well. Measured on a 1280x720 synthetic render (shaded, textured ellipse on a
flat background), one core:

    Pillow compress_level 1 / 3 / 6     30 / 43 /  88 ms    266 / 241 / 190 KiB
    Up filter + zlib level 1 / 3 / 6    12 / 24 /  65 ms    262 / 231 / 175 KiB

Level 1 is the default: 2.5x faster than Pillow's fastest setting at the same size, so two encode
workers keep up with a fast GPU, and each step up in level buys only ~10% smaller files for twice
the time. Recompress offline (oxipng, zopfli) when size matters more than throughput.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping

import numpy as np

__all__ = ["PNG_COMPRESS_LEVEL", "encode_png"]

PNG_COMPRESS_LEVEL = 1
_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_FILTER_UP = 2
_SRGB_PERCEPTUAL = b"\x00"


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def encode_png(
    image: np.ndarray, *, alpha: bool = True, level: int = PNG_COMPRESS_LEVEL, text: Mapping[str, str] | None = None
) -> bytes:
    """Encode an 8-bit image as PNG.

    Parameters
    ----------
    image : (H, W, 4), (H, W, 3) or (H, W) uint8
        sRGB-encoded, straight alpha, row 0 at the top; grey is written as RGB.
    alpha : bool
        Keep the alpha channel of an (H, W, 4) image (colour type RGBA); False writes RGB.
    level : int
        zlib level, 0-9.
    text : mapping of str to str, optional
        tEXt chunks (keyword: text, Latin-1), written before the pixels so that a reader finds
        them in the file's first bytes.

    Returns
    -------
    bytes
        A complete PNG file.
    """
    if image.dtype != np.uint8 or not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] in (3, 4))):
        raise ValueError(f"encode_png expects (H, W[, 3|4]) uint8, got {image.shape} {image.dtype}")
    if image.ndim == 2:
        image = np.repeat(image[:, :, None], 3, axis=2)
    height, width = image.shape[:2]
    channels = 4 if alpha and image.shape[2] == 4 else 3
    alpha = channels == 4
    rows = image[:, :, :channels].reshape(height, width * channels)
    # Each scanline: filter byte then row minus the row above (mod 256); the first row is unchanged.
    filtered = np.empty((height, width * channels + 1), np.uint8)
    filtered[:, 0] = _FILTER_UP
    filtered[0, 1:] = rows[0]
    np.subtract(rows[1:], rows[:-1], out=filtered[1:, 1:])
    header = struct.pack(">IIBBBBB", width, height, 8, 6 if alpha else 2, 0, 0, 0)
    notes = [
        _chunk(b"tEXt", key.encode("latin-1") + b"\x00" + value.encode("latin-1"))
        for key, value in (text or {}).items()
    ]
    return b"".join(
        (
            _SIGNATURE,
            _chunk(b"IHDR", header),
            _chunk(b"sRGB", _SRGB_PERCEPTUAL),
            *notes,
            _chunk(b"IDAT", zlib.compress(filtered.data, level)),
            _chunk(b"IEND", b""),
        )
    )
