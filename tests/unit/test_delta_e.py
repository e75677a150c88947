"""The colour maths of the reference comparison (benchmarks/reference/delta_e.py).

CIEDE2000 is checked against the 34 test pairs of Sharma, Wu and Dalal (2005, Table 1), which were
chosen to straddle the formula's branches (hue wrap-around, achromatic pairs, the rotation term);
sRGB to L*a*b* against the white point and published values; the picture metrics on small
pictures whose answers follow from their construction.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks" / "reference"))

from delta_e import ciede2000, compare, gamma22_to_srgb8, srgb8_to_lab, unpremultiply

# L1, a1, b1, L2, a2, b2, ΔE00: Sharma, Wu and Dalal, Color Res. Appl. 30 (1), 2005, Table 1.
SHARMA_PAIRS = np.array(
    [
        [50.0000, 2.6772, -79.7751, 50.0000, 0.0000, -82.7485, 2.0425],
        [50.0000, 3.1571, -77.2803, 50.0000, 0.0000, -82.7485, 2.8615],
        [50.0000, 2.8361, -74.0200, 50.0000, 0.0000, -82.7485, 3.4412],
        [50.0000, -1.3802, -84.2814, 50.0000, 0.0000, -82.7485, 1.0000],
        [50.0000, -1.1848, -84.8006, 50.0000, 0.0000, -82.7485, 1.0000],
        [50.0000, -0.9009, -85.5211, 50.0000, 0.0000, -82.7485, 1.0000],
        [50.0000, 0.0000, 0.0000, 50.0000, -1.0000, 2.0000, 2.3669],
        [50.0000, -1.0000, 2.0000, 50.0000, 0.0000, 0.0000, 2.3669],
        [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0009, 7.1792],
        [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0010, 7.1792],
        [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0011, 7.2195],
        [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0012, 7.2195],
        [50.0000, -0.0010, 2.4900, 50.0000, 0.0009, -2.4900, 4.8045],
        [50.0000, -0.0010, 2.4900, 50.0000, 0.0010, -2.4900, 4.8045],
        [50.0000, -0.0010, 2.4900, 50.0000, 0.0011, -2.4900, 4.7461],
        [50.0000, 2.5000, 0.0000, 50.0000, 0.0000, -2.5000, 4.3065],
        [50.0000, 2.5000, 0.0000, 73.0000, 25.0000, -18.0000, 27.1492],
        [50.0000, 2.5000, 0.0000, 61.0000, -5.0000, 29.0000, 22.8977],
        [50.0000, 2.5000, 0.0000, 56.0000, -27.0000, -3.0000, 31.9030],
        [50.0000, 2.5000, 0.0000, 58.0000, 24.0000, 15.0000, 19.4535],
        [50.0000, 2.5000, 0.0000, 50.0000, 3.1736, 0.5854, 1.0000],
        [50.0000, 2.5000, 0.0000, 50.0000, 3.2972, 0.0000, 1.0000],
        [50.0000, 2.5000, 0.0000, 50.0000, 1.8634, 0.5757, 1.0000],
        [50.0000, 2.5000, 0.0000, 50.0000, 3.2592, 0.3350, 1.0000],
        [60.2574, -34.0099, 36.2677, 60.4626, -34.1751, 39.4387, 1.2644],
        [63.0109, -31.0961, -5.8663, 62.8187, -29.7946, -4.0864, 1.2630],
        [61.2901, 3.7196, -5.3901, 61.4292, 2.2480, -4.9620, 1.8731],
        [35.0831, -44.1164, 3.7933, 35.0232, -40.0716, 1.5901, 1.8645],
        [22.7233, 20.0904, -46.6940, 23.0331, 14.9730, -42.5619, 2.0373],
        [36.4612, 47.8580, 18.3852, 36.2715, 50.5065, 21.2231, 1.4146],
        [90.8027, -2.0831, 1.4410, 91.1528, -1.6435, 0.0447, 1.4441],
        [90.9257, -0.5406, -0.9208, 88.6381, -0.8985, -0.7239, 1.5381],
        [6.7747, -0.2908, -2.4247, 5.8714, -0.0985, -2.2286, 0.6377],
        [2.0776, 0.0795, -1.1350, 0.9033, -0.0636, -0.5514, 0.9082],
    ]
)


def test_ciede2000_gives_the_published_difference_of_each_of_the_34_test_pairs_both_ways():
    first, second, expected = SHARMA_PAIRS[:, :3], SHARMA_PAIRS[:, 3:6], SHARMA_PAIRS[:, 6]
    assert len(SHARMA_PAIRS) == 34
    np.testing.assert_allclose(ciede2000(first, second), expected, atol=5e-5)
    np.testing.assert_allclose(ciede2000(second, first), expected, atol=5e-5)
    assert np.all(ciede2000(first, first) == 0.0)


def test_srgb_to_lab_maps_the_white_point_and_primaries_to_their_published_values():
    rgb = np.array([[255, 255, 255], [0, 0, 0], [128, 128, 128], [255, 0, 0], [0, 255, 0], [0, 0, 255]], np.uint8)
    expected = np.array(
        [
            [100.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [53.585, 0.0, 0.0],  # L* of sRGB 128: Y = 0.21586, 116 Y^(1/3) - 16
            [53.2408, 80.0925, 67.2032],
            [87.7347, -86.1827, 83.1793],
            [32.2970, 79.1875, -107.8602],
        ]
    )
    np.testing.assert_allclose(srgb8_to_lab(rgb), expected, atol=2e-2)


def test_a_gamma_2_2_colour_re_encodes_to_the_srgb_code_of_the_same_linear_value():
    codes = np.arange(256, dtype=np.uint8)
    linear = (codes / 255.0) ** 2.2
    srgb = np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1 / 2.4) - 0.055)
    np.testing.assert_array_equal(gamma22_to_srgb8(codes), np.round(srgb * 255.0).astype(np.uint8))
    assert gamma22_to_srgb8(np.uint8(0)) == 0 and gamma22_to_srgb8(np.uint8(255)) == 255


def disc(shift: int = 0, colour=(180, 90, 40)) -> np.ndarray:
    """A 32x32 picture of a filled disc of radius 10 about (16, 16 + shift) on transparent black."""
    y, x = np.mgrid[:32, :32]
    inside = (y - 16) ** 2 + (x - 16 - shift) ** 2 <= 100
    picture = np.zeros((32, 32, 4), np.uint8)
    picture[inside] = (*colour, 255)
    return picture


def test_a_picture_against_itself_differs_nowhere():
    result = compare(disc(), disc())
    assert result.silhouette_off == 0 and result.silhouette_within_1px
    assert result.mean_delta_e == 0.0 and result.p95_shift_tolerant == 0.0 and result.mean_delta_l == 0.0
    assert result.covered == int((disc()[..., 3] == 255).sum())


def test_a_one_pixel_shift_moves_the_silhouette_within_one_pixel_and_the_tolerant_difference_ignores_it():
    gradient = disc()
    gradient[..., 0] = np.where(gradient[..., 3] > 0, np.arange(32, dtype=np.uint8)[None, :] * 8, 0)
    shifted = np.roll(gradient, 1, axis=1)
    result = compare(gradient, shifted)
    assert result.silhouette_off > 0 and result.silhouette_within_1px
    assert result.mean_delta_e > 1.0  # each pixel now holds its left neighbour's colour
    assert result.p95_shift_tolerant == pytest.approx(0.0, abs=1e-9)  # ...which the 3x3 search finds
    far = compare(gradient, np.roll(gradient, 3, axis=1))
    assert not far.silhouette_within_1px and far.p95_shift_tolerant > 1.0


def test_a_uniform_colour_offset_shows_as_that_colours_difference_everywhere():
    lighter = compare(disc(colour=(180, 90, 40)), disc(colour=(190, 100, 50)))
    lab = srgb8_to_lab(np.array([[180, 90, 40], [190, 100, 50]], np.uint8))
    expected = ciede2000(lab[0], lab[1])
    assert lighter.mean_delta_e == pytest.approx(expected)
    assert lighter.p95_shift_tolerant == pytest.approx(expected)
    assert lighter.mean_delta_l == pytest.approx(lab[1, 0] - lab[0, 0])
    assert lighter.silhouette_off == 0


def test_unpremultiply_divides_colour_by_coverage_and_leaves_empty_pixels_black():
    premultiplied = np.array([[[100, 50, 0, 128], [200, 100, 50, 255], [0, 0, 0, 0], [3, 2, 1, 4]]], np.uint8)
    straight = unpremultiply(premultiplied)
    np.testing.assert_array_equal(straight[..., 3], premultiplied[..., 3])
    np.testing.assert_array_equal(straight[0, 0, :3], [199, 100, 0])  # 100 * 255 / 128 = 199.2
    np.testing.assert_array_equal(straight[0, 1, :3], [200, 100, 50])
    np.testing.assert_array_equal(straight[0, 2, :3], [0, 0, 0])
    np.testing.assert_array_equal(straight[0, 3, :3], [191, 128, 64])  # 3 * 255 / 4 = 191.25


def test_a_stroke_thinner_than_a_pixel_covered_half_in_one_picture_and_a_quarter_in_the_other_is_within_1px():
    half, quarter = np.zeros((8, 8, 4), np.uint8), np.zeros((8, 8, 4), np.uint8)
    half[:, 4] = (200, 200, 200, 128)  # 2 of 4 samples: covered
    quarter[:, 4] = (200, 200, 200, 64)  # 1 of 4: not covered, but the stroke is there
    result = compare(half, quarter)
    assert result.silhouette_off == 8 and result.silhouette_within_1px
    missing = compare(half, np.zeros_like(half))
    assert missing.silhouette_off == 8 and not missing.silhouette_within_1px
