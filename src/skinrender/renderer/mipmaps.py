"""Texture mip chains made on the CPU, as llvmpipe's glGenerateMipmap makes them.

llvmpipe generates the code of its mipmap blit again in every process, for every texture format
and power-of-two-ness: 0.05 - 0.15 s each, more than a still's first frame spends drawing, where
numpy makes a 1024 x 1024 texture's chain in 0.02 - 0.04 s. Each level is the level above it
resampled as that blit does: bilinear at the centre of each new texel (a 2 x 2 box where a side
halves exactly), edges clamped, with weights in 256ths. A linear texture's codes are lerped in
llvmpipe's fixed point, across then down, so its levels are llvmpipe's exactly; an sRGB texture
is filtered in floating point, its colour in linear light, and rounded to the nearest code:
within a few codes of llvmpipe's, whose sRGB encoding is an approximation
(tests/gl/test_texture_mipmaps.py).
"""

from __future__ import annotations

from functools import cache

import numpy as np

# A linear value is encoded through a table of ENCODE_STEPS + 1 steps: one step moves the encoded
# value by at most 0.05 of a code (12.92, the curve's steepest slope, x 255 / 65535).
ENCODE_STEPS = 65535


@cache
def _tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """sRGB code -> linear value, code -> code / 255 (alpha), and linear value in steps of
    1 / ENCODE_STEPS -> nearest sRGB code."""
    code = np.arange(256) / 255.0
    decode = np.where(code <= 0.04045, code / 12.92, ((code + 0.055) / 1.055) ** 2.4).astype(np.float32)
    linear = np.arange(ENCODE_STEPS + 1) / ENCODE_STEPS
    encoded = np.where(linear <= 0.0031308, linear * 12.92, 1.055 * linear ** (1 / 2.4) - 0.055)
    return decode, code.astype(np.float32), np.rint(encoded * 255.0).astype(np.uint8)


def level_sizes(width: int, height: int) -> list[tuple[int, int]]:
    """(width, height) of each level below the first, as OpenGL sizes them, down to 1 x 1."""
    sizes = []
    while width > 1 or height > 1:
        width, height = max(1, width // 2), max(1, height // 2)
        sizes.append((width, height))
    return sizes


def _taps(old: int, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each of ``size`` new texels along a side of ``old``: the two old texels the blit's
    bilinear sample at its centre reads, and the second one's weight in 256ths (llvmpipe's)."""
    at = (np.arange(size) + 0.5) * (old / size) - 0.5
    first = np.clip(np.floor(at), 0, old - 1).astype(np.intp)
    weight = np.rint(np.clip(at - first, 0.0, 1.0) * 256).astype(np.int32)
    return first, np.minimum(first + 1, old - 1), weight


def _resample(values: np.ndarray, axis: int, size: int) -> np.ndarray:
    """``values`` ((h, w, c), float32 or int32 codes) resampled to ``size`` texels along
    ``axis``; codes with llvmpipe's fixed-point lerp, rounded to the nearest code."""
    old = values.shape[axis]
    if old == size:
        return values
    if old == 2 * size:  # halfway between texels 2i and 2i + 1 (weight 128): slices, no gather
        even, odd = [slice(None)] * values.ndim, [slice(None)] * values.ndim
        even[axis], odd[axis] = slice(0, None, 2), slice(1, None, 2)
        low, high = values[tuple(even)], values[tuple(odd)]
        if values.dtype == np.int32:
            return low + ((high - low + 1) >> 1)
        return (low + high) * np.float32(0.5)
    first, second, taps = _taps(old, size)
    weight = taps.reshape([-1 if a == axis else 1 for a in range(values.ndim)])
    low = np.take(values, first, axis=axis)
    step = np.take(values, second, axis=axis) - low
    if values.dtype == np.int32:
        return low + ((step * weight + 128) >> 8)
    return low + step * (weight * np.float32(1 / 256))


def mip_chain(pixels: np.ndarray, srgb: bool) -> list[np.ndarray]:
    """The levels below ``pixels`` ((H, W, 4) uint8), largest first, each (h, w, 4) uint8.

    ``srgb``: the colour channels are sRGB codes, filtered in linear light (alpha is linear).
    """
    decode, unit, encode = _tables()
    levels = []
    level = pixels
    for width, height in level_sizes(pixels.shape[1], pixels.shape[0]):
        if srgb:
            values = np.take(decode, level)
            values[..., 3] = np.take(unit, level[..., 3])
            # down first: the same sums to float rounding, and the rows then stay contiguous
            values = _resample(_resample(values, 0, height), 1, width)
            level = np.empty((height, width, 4), np.uint8)
            level[..., :3] = encode[(values[..., :3] * np.float32(ENCODE_STEPS) + np.float32(0.5)).astype(np.uint16)]
            level[..., 3] = values[..., 3] * np.float32(255) + np.float32(0.5)
        else:
            level = _resample(_resample(level.astype(np.int32), 1, width), 0, height).astype(np.uint8)
        levels.append(level)
    return levels
