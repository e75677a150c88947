"""CPU mip chains (skinrender.renderer.mipmaps): OpenGL's level sizes and the blit's filter."""

from __future__ import annotations

import numpy as np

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
