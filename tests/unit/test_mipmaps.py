"""CPU mip chains (skinrender.renderer.mipmaps): OpenGL's level sizes and the blit's filter."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from skinrender.renderer.mipmaps import level_sizes, mip_chain


def test_level_sizes_halve_each_side_rounding_down_to_one():
    assert level_sizes(4, 4) == [(2, 2), (1, 1)]
    assert level_sizes(100, 1000) == [
        (50, 500),
        (25, 250),
        (12, 125),
        (6, 62),
        (3, 31),
        (1, 15),
        (1, 7),
        (1, 3),
        (1, 1),
    ]
    assert level_sizes(1, 1) == []


def test_srgb_colour_is_averaged_in_linear_light_and_alpha_linearly():
    pixels = np.zeros((2, 2, 4), np.uint8)
    pixels[0, :, :3] = 255  # half the texels white, half black
    pixels[:, 0, 3] = 255  # half opaque
    (level,) = mip_chain(pixels, srgb=True)
    # linear 0.5 encodes to 1.055 * 0.5 ** (1 / 2.4) - 0.055 = 0.7354 -> code 187.5 -> 188
    assert level.tolist() == [[[188, 188, 188, 128]]]
    (plain,) = mip_chain(pixels, srgb=False)
    # codes are lerped in llvmpipe's fixed point: x + ((y - x) * 128 + 128) // 256, across then down
    assert plain.tolist() == [[[128, 128, 128, 128]]]


def test_each_level_is_made_from_the_level_above_it():
    rng = np.random.default_rng(3)
    pixels = rng.integers(0, 256, (8, 8, 4), dtype=np.uint8)
    chain = mip_chain(pixels, srgb=False)
    assert [level.shape for level in chain] == [(4, 4, 4), (2, 2, 4), (1, 1, 4)]
    codes = pixels.astype(int)
    across = codes[:, 0::2] + ((codes[:, 1::2] - codes[:, 0::2]) * 128 + 128) // 256
    down = across[0::2] + ((across[1::2] - across[0::2]) * 128 + 128) // 256
    assert np.array_equal(chain[0], down)
    assert all(np.array_equal(a, b) for a, b in zip(chain[1:], mip_chain(chain[0], srgb=False), strict=True))


def test_an_odd_side_is_sampled_bilinearly_at_the_new_texel_centres():
    row = np.zeros((1, 5, 4), np.uint8)
    row[0, :, 0] = [0, 40, 80, 120, 160]
    (half, quarter) = mip_chain(row, srgb=False)[:2]
    # 5 -> 2: the new centres lie 1.25 and 3.75 texels from the left edge, so 0.75 of the way
    # from texel 0's centre to texel 1's (0 + 40 * 192 / 256) and 0.25 from texel 3's to 4's
    assert half[0, :, 0].tolist() == [30, 130]
    assert quarter[0, :, 0].tolist() == [80]


def _reference_resample(values: np.ndarray, axis: int, size: int) -> np.ndarray:
    """The blit's filter along one axis, level by level in whole arrays (the chain's first
    implementation, kept here as the reference of the banded one)."""
    old = values.shape[axis]
    if old == size:
        return values
    if old == 2 * size:
        low, high = np.take(values, np.arange(0, old, 2), axis=axis), np.take(values, np.arange(1, old, 2), axis=axis)
        if values.dtype == np.int32:
            return low + ((high - low + 1) >> 1)
        return (low + high) * np.float32(0.5)
    at = (np.arange(size) + 0.5) * (old / size) - 0.5
    first = np.clip(np.floor(at), 0, old - 1).astype(np.intp)
    taps = np.rint(np.clip(at - first, 0.0, 1.0) * 256).astype(np.int32)
    weight = taps.reshape([-1 if a == axis else 1 for a in range(values.ndim)])
    low = np.take(values, first, axis=axis)
    step = np.take(values, np.minimum(first + 1, old - 1), axis=axis) - low
    if values.dtype == np.int32:
        return low + ((step * weight + 128) >> 8)
    return low + step * (weight * np.float32(1 / 256))


def _reference_chain(pixels: np.ndarray, srgb: bool) -> list[np.ndarray]:
    code = np.arange(256) / 255.0
    decode = np.where(code <= 0.04045, code / 12.92, ((code + 0.055) / 1.055) ** 2.4).astype(np.float32)
    linear = np.arange(65536) / 65535
    encode = np.rint(np.where(linear <= 0.0031308, linear * 12.92, 1.055 * linear ** (1 / 2.4) - 0.055) * 255.0)
    encode = encode.astype(np.uint8)
    levels, level = [], pixels
    height, width = pixels.shape[:2]
    while width > 1 or height > 1:
        width, height = max(1, width // 2), max(1, height // 2)
        if srgb:
            values = decode[level]
            values[..., 3] = code.astype(np.float32)[level[..., 3]]
            values = _reference_resample(_reference_resample(values, 0, height), 1, width)
            level = np.empty((height, width, 4), np.uint8)
            level[..., :3] = encode[(values[..., :3] * np.float32(65535) + np.float32(0.5)).astype(np.uint16)]
            level[..., 3] = values[..., 3] * np.float32(255) + np.float32(0.5)
        else:
            codes = level.astype(np.int32)
            level = _reference_resample(_reference_resample(codes, 1, width), 0, height).astype(np.uint8)
        levels.append(level)
    return levels


def _every_pair() -> np.ndarray:
    """512 x 512 texels whose 2 x 2 blocks hold every pair of codes one above the other in each
    channel, beside random pairs: the whole table of pair sums is read."""
    rng = np.random.default_rng(11)
    pixels = rng.integers(0, 256, (512, 512, 4), dtype=np.uint8)
    above, below = np.meshgrid(np.arange(256), np.arange(256), indexing="ij")
    pixels[0::2, 0::2] = (above[..., None] + np.arange(4) * 64) % 256  # each channel in another order
    pixels[1::2, 0::2] = below[..., None]
    return pixels


@pytest.mark.parametrize("srgb", [True, False], ids=["srgb", "linear"])
@pytest.mark.parametrize(
    "shape",
    [(256, 256), (64, 512), (128, 16), (100, 60), (45, 33), (2, 6), (1, 37), (37, 1), (1, 1)],
    ids=lambda shape: "x".join(map(str, shape)),
)
def test_the_chain_is_the_reference_filter_bit_for_bit(shape, srgb):
    pixels = np.random.default_rng(shape[0] * 1000 + shape[1]).integers(0, 256, (*shape, 4), dtype=np.uint8)
    chain, reference = mip_chain(pixels, srgb), _reference_chain(pixels, srgb)
    assert len(chain) == len(reference)
    for level, expected in zip(chain, reference, strict=True):
        assert level.dtype == np.uint8
        np.testing.assert_array_equal(level, expected)


@pytest.mark.parametrize("srgb", [True, False], ids=["srgb", "linear"])
def test_every_pair_of_codes_filters_as_the_reference_does(srgb):
    pixels = _every_pair()
    for level, expected in zip(mip_chain(pixels, srgb), _reference_chain(pixels, srgb), strict=True):
        np.testing.assert_array_equal(level, expected)


@pytest.mark.parametrize("srgb", [True, False], ids=["srgb", "linear"])
def test_a_large_textures_chain_needs_little_memory_beyond_its_levels(srgb):
    # Decoding whole levels took 47 MB of temporaries for 1024 x 1024 (31 MB linear): float32
    # values and np.take's intp indices. Bands of rows keep them to a fraction of the texture.
    pixels = np.random.default_rng(5).integers(0, 256, (1024, 1024, 4), dtype=np.uint8)
    mip_chain(pixels[:2, :2], srgb)  # the tables, made once per process
    tracemalloc.start()
    try:
        chain = mip_chain(pixels, srgb)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak - sum(level.nbytes for level in chain) < pixels.nbytes / 4
