"""Texture mip chains made on the CPU, as llvmpipe's glGenerateMipmap makes them.

llvmpipe generates the code of its mipmap blit again in every process, for every texture format
and power-of-two-ness: 0.05 - 0.15 s each, more than a still's first frame spends drawing, where
numpy makes a 1024 x 1024 texture's chain in about 0.012 s (sRGB) or 0.002 s (linear). Each level
is the level above it resampled as that blit does: bilinear at the centre of each new texel (a
2 x 2 box where a side halves exactly), edges clamped, with weights in 256ths. A linear texture's
codes are lerped in llvmpipe's fixed point, across then down, so its levels are llvmpipe's
exactly; an sRGB texture is filtered in floating point, its colour in linear light, and rounded to
the nearest code: within a few codes of llvmpipe's, whose sRGB encoding is an approximation
(tests/gl/test_texture_mipmaps.py). A level that halves on both sides (every level of a
power-of-two texture) is made band by band of rows, from tables, with the general filter's
roundings: whole levels of float32 and the intp indices of their lookups took 47 MB of
temporaries for 1024 x 1024, slow to map in a fresh process.
"""

from __future__ import annotations

from functools import cache

import numpy as np

# A linear value is encoded through a table of ENCODE_STEPS + 1 steps: one step moves the encoded
# value by at most 0.05 of a code (12.92, the curve's steepest slope, x 255 / 65535).
ENCODE_STEPS = 65535
# New texels per band of a level halved on both sides: the band's temporaries (about 0.6 MB)
# stay in the cache (measured fastest on 1024 x 1024, sRGB).
BAND_TEXELS = 4096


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
    levels = []
    level = np.ascontiguousarray(pixels, dtype=np.uint8)
    for width, height in level_sizes(pixels.shape[1], pixels.shape[0]):
        if level.shape[:2] == (2 * height, 2 * width):
            level = _halve_srgb(level) if srgb else _halve_linear(level)
        else:
            level = _resample_level(level, srgb, width, height)
        levels.append(level)
    return levels


def _band_rows(height: int, width: int) -> int:
    """Rows in a band of a level halved to (height, width): about BAND_TEXELS texels, one row at
    least, all of them at most."""
    return min(height, max(1, BAND_TEXELS // width))


def _bands(height: int, width: int) -> list[slice]:
    """The rows of a level halved to (height, width), band by band: a band's temporaries stay in
    the cache, where a whole level's would not (64 MB of float32 for 2048 x 2048)."""
    step = _band_rows(height, width)
    return [slice(top, min(top + step, height)) for top in range(0, height, step)]


def _halve_linear(level: np.ndarray) -> np.ndarray:
    """``level`` halved on both sides with llvmpipe's fixed-point lerp at weight 128, across then
    down: ``x + ((y - x + 1) >> 1)``, that is ``(x | y) - ((x ^ y) >> 1)``, here on the four codes of
    a texel at once (no code borrows from its neighbour: ``x | y >= (x ^ y) >> 1``)."""
    height, width = level.shape[0] // 2, level.shape[1] // 2
    texels = level.view(np.uint32).reshape(2 * height, 2 * width)
    out = np.empty((height, width, 4), np.uint8)
    halved = out.view(np.uint32).reshape(height, width)
    step = _band_rows(height, width)
    across, spare = np.empty((2 * step, width), np.uint32), np.empty((2 * step, width), np.uint32)
    for band in _bands(height, width):
        rows = texels[2 * band.start : 2 * band.stop]
        mean, scratch = across[: len(rows)], spare[: len(rows)]
        _mean_up(rows[:, 0::2], rows[:, 1::2], mean, scratch)
        _mean_up(mean[0::2], mean[1::2], halved[band], scratch[: len(rows) // 2])
    return out


_LOW_BITS = np.uint32(0x7F7F7F7F)  # each code's bits after a shift right of the four packed codes


def _mean_up(x: np.ndarray, y: np.ndarray, out: np.ndarray, scratch: np.ndarray) -> None:
    """``out = (x + y + 1) >> 1`` per byte of uint32 texels, without a wider type."""
    np.bitwise_xor(x, y, out=scratch)
    np.right_shift(scratch, 1, out=scratch)
    np.bitwise_and(scratch, _LOW_BITS, out=scratch)
    np.bitwise_or(x, y, out=out)
    np.subtract(out, scratch, out=out)


@cache
def _pair_sums() -> tuple[np.ndarray, np.ndarray]:
    """The float32 sums of two decoded codes, indexed by ``256 * a + b`` (either way round: float
    addition commutes): of colour codes and of alpha codes."""
    decode, unit, _ = _tables()
    return (decode[:, None] + decode[None, :]).ravel(), (unit[:, None] + unit[None, :]).ravel()


# A texel of a level halved on both sides is ((a + b) * 0.5 + (c + d) * 0.5) * 0.5 of the decoded
# values (a, b above c, d: rows halved first), in float32: halving is exact, so it is
# (pair(a, b) + pair(c, d)) / 4, and its scaled value x 65535 (colour) or x 255 (alpha) is that sum
# times 65535 / 4 or 255 / 4, both exact in float32: the same roundings, so the same codes.
_SCALES = np.array([ENCODE_STEPS / 4] * 3 + [255 / 4], np.float32)


def _halve_srgb(level: np.ndarray) -> np.ndarray:
    """``level`` (sRGB colour, linear alpha) halved on both sides, band by band: each pair of codes
    one above the other is one uint16 looked up in a table of their decoded sums (256 KB), no level
    is decoded whole, and the lookup writes the pairs of even and odd columns apart, so that their
    sums are made of contiguous rows."""
    colour, alpha = _pair_sums()
    encode = _tables()[2]
    height, width = level.shape[0] // 2, level.shape[1] // 2
    step = _band_rows(height, width)
    rows = level.reshape(2 * height, 8 * width)
    out = np.empty((height, width, 4), np.uint8)
    pairs = np.empty((step, 8 * width, 2), np.uint8)  # the codes of a pair side by side: one uint16
    sums = np.empty((step, 2, width, 4), np.float32)  # [row, column parity, column, channel]
    halved = np.empty((step, width, 4), np.float32)
    scaled = np.empty((step, width, 4), np.uint16)
    for band in _bands(height, width):
        n = band.stop - band.start
        codes, pair = rows[2 * band.start : 2 * band.stop], sums[:n]
        pairs[:n, :, 0], pairs[:n, :, 1] = codes[0::2], codes[1::2]
        index = pairs[:n].view(np.uint16).reshape(n, width, 2, 4).transpose(0, 2, 1, 3)
        np.take(colour, index, out=pair, mode="clip")
        pair[..., 3] = np.take(alpha, index[..., 3], mode="clip")
        total = np.add(pair[:, 0], pair[:, 1], out=halved[:n])
        np.multiply(total, _SCALES, out=total)
        np.add(total, np.float32(0.5), out=total)
        np.copyto(scaled[:n], total, casting="unsafe")  # truncates, as a cast to an integer does
        np.take(encode, scaled[:n], out=out[band], mode="clip")
        out[band, :, 3] = scaled[:n, :, 3]
    return out


def _resample_level(level: np.ndarray, srgb: bool, width: int, height: int) -> np.ndarray:
    """The level below ``level`` where a side does not halve exactly (npot sizes, a side of 1)."""
    if not srgb:
        return _resample(_resample(level.astype(np.int32), 1, width), 0, height).astype(np.uint8)
    decode, unit, encode = _tables()
    values = np.take(decode, level)
    values[..., 3] = np.take(unit, level[..., 3])
    # down first: the same sums to float rounding, and the rows then stay contiguous
    values = _resample(_resample(values, 0, height), 1, width)
    out = np.empty((height, width, 4), np.uint8)
    out[..., :3] = encode[(values[..., :3] * np.float32(ENCODE_STEPS) + np.float32(0.5)).astype(np.uint16)]
    out[..., 3] = values[..., 3] * np.float32(255) + np.float32(0.5)
    return out
