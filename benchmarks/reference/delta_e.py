"""Colour differences of two renders in CIELAB: sRGB to L*a*b* (D65), CIEDE2000, and the metrics
bench_reference.py reports for a pair of RGBA pictures.

Everything is vectorised numpy over whole images. The CIEDE2000 formula follows Sharma, Wu and
Dalal, "The CIEDE2000 color-difference formula: implementation notes, supplementary test data, and
mathematical observations", Color Research and Application 30 (1), 2005, with its conventions for
hue angles of achromatic colours (h = 0, no hue difference) and for the mean hue across 0/360 degrees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skinrender.colour import linear_to_srgb, srgb_to_linear

__all__ = [
    "COVERED_ALPHA",
    "Comparison",
    "ciede2000",
    "compare",
    "difference_picture",
    "gamma22_to_srgb8",
    "srgb8_to_lab",
    "unpremultiply",
]

# sRGB (IEC 61966-2-1) linear RGB to CIE XYZ, D65; its row sums are the white point, so an sRGB
# grey has a* = b* = 0 exactly.
SRGB_TO_XYZ = np.array(
    [
        [0.4124564, 0.3575761, 0.1804375],
        [0.2126729, 0.7151522, 0.0721750],
        [0.0193339, 0.1191920, 0.9503041],
    ]
)
WHITE = SRGB_TO_XYZ.sum(axis=1)
COVERED_ALPHA = 128  # a pixel is covered where at least half of it is (alpha >= 128 of 255)


def srgb8_to_lab(rgb: np.ndarray) -> np.ndarray:
    """CIE L*a*b* (D65 white) of sRGB-encoded 8-bit colours.

    Parameters
    ----------
    rgb : (..., 3) uint8 sRGB

    Returns
    -------
    (..., 3) float64 L* (0 to 100), a*, b*
    """
    linear = srgb_to_linear(np.asarray(rgb, np.float64) / 255.0)
    xyz = (linear @ SRGB_TO_XYZ.T) / WHITE
    delta = 6.0 / 29.0
    f = np.where(xyz > delta**3, np.cbrt(xyz), xyz / (3.0 * delta**2) + 4.0 / 29.0)
    return np.stack([116.0 * f[..., 1] - 16.0, 500.0 * (f[..., 0] - f[..., 1]), 200.0 * (f[..., 1] - f[..., 2])], -1)


def ciede2000(lab1: np.ndarray, lab2: np.ndarray) -> np.ndarray:
    """CIEDE2000 colour difference (kL = kC = kH = 1) of broadcastable (..., 3) L*a*b* arrays."""
    lab1, lab2 = np.broadcast_arrays(np.asarray(lab1, np.float64), np.asarray(lab2, np.float64))
    l1, a1, b1 = np.moveaxis(lab1, -1, 0)
    l2, a2, b2 = np.moveaxis(lab2, -1, 0)
    chroma_mean = (np.hypot(a1, b1) + np.hypot(a2, b2)) / 2.0
    g = 0.5 * (1.0 - np.sqrt(chroma_mean**7 / (chroma_mean**7 + 25.0**7)))
    a1, a2 = (1.0 + g) * a1, (1.0 + g) * a2
    c1, c2 = np.hypot(a1, b1), np.hypot(a2, b2)
    h1 = np.where(c1 > 0.0, np.degrees(np.arctan2(b1, a1)) % 360.0, 0.0)
    h2 = np.where(c2 > 0.0, np.degrees(np.arctan2(b2, a2)) % 360.0, 0.0)
    chromatic = (c1 * c2) > 0.0

    dh = h2 - h1
    dh = np.where(dh > 180.0, dh - 360.0, np.where(dh < -180.0, dh + 360.0, dh))
    dh = np.where(chromatic, dh, 0.0)
    d_lightness, d_chroma = l2 - l1, c2 - c1
    d_hue = 2.0 * np.sqrt(c1 * c2) * np.sin(np.radians(dh / 2.0))

    lightness = (l1 + l2) / 2.0
    chroma = (c1 + c2) / 2.0
    hue_sum = h1 + h2
    wrapped = np.abs(h1 - h2) > 180.0
    hue = np.where(wrapped, np.where(hue_sum < 360.0, hue_sum + 360.0, hue_sum - 360.0), hue_sum) / 2.0
    hue = np.where(chromatic, hue, hue_sum)

    t = (
        1.0
        - 0.17 * np.cos(np.radians(hue - 30.0))
        + 0.24 * np.cos(np.radians(2.0 * hue))
        + 0.32 * np.cos(np.radians(3.0 * hue + 6.0))
        - 0.20 * np.cos(np.radians(4.0 * hue - 63.0))
    )
    rotation = 30.0 * np.exp(-(((hue - 275.0) / 25.0) ** 2))
    rc = 2.0 * np.sqrt(chroma**7 / (chroma**7 + 25.0**7))
    sl = 1.0 + 0.015 * (lightness - 50.0) ** 2 / np.sqrt(20.0 + (lightness - 50.0) ** 2)
    sc = 1.0 + 0.045 * chroma
    sh = 1.0 + 0.015 * chroma * t
    rt = -np.sin(np.radians(2.0 * rotation)) * rc
    terms = (d_lightness / sl) ** 2 + (d_chroma / sc) ** 2 + (d_hue / sh) ** 2 + rt * (d_chroma / sc) * (d_hue / sh)
    return np.sqrt(np.maximum(terms, 0.0))


def gamma22_to_srgb8(rgb: np.ndarray) -> np.ndarray:
    """8-bit colours encoded as ``x ** (1 / 2.2)`` (what the Sample Viewer writes) re-encoded with the
    sRGB curve, so both pictures of a comparison use the same encoding."""
    linear = (np.asarray(rgb, np.float64) / 255.0) ** 2.2
    return np.clip(np.round(linear_to_srgb(linear) * 255.0), 0, 255).astype(np.uint8)


def unpremultiply(rgba: np.ndarray) -> np.ndarray:
    """Straight-alpha (H, W, 4) uint8 of a premultiplied one, in whatever encoding its colours are.

    The viewer's canvas holds premultiplied colour: its MSAA resolve averages the transparent clear
    colour into edge pixels and its blending writes ``colour * alpha``; dividing by alpha gives the
    mean encoded colour of what covers the pixel, as skinrender's straight-alpha PNG has it.
    """
    rgba = np.asarray(rgba)
    alpha = rgba[..., 3:].astype(np.float64)
    rgb = np.where(alpha > 0, rgba[..., :3] * 255.0 / np.maximum(alpha, 1.0), 0.0)
    return np.concatenate([np.clip(np.round(rgb), 0, 255).astype(np.uint8), rgba[..., 3:]], -1)


def _neighbours(image: np.ndarray, fill) -> np.ndarray:
    """(9, H, W, ...) the 3x3 neighbourhood of every pixel (``fill`` beyond the edges)."""
    h, w = image.shape[:2]
    padded = np.pad(image, ((1, 1), (1, 1)) + ((0, 0),) * (image.ndim - 2), constant_values=fill)
    return np.stack([padded[dy : dy + h, dx : dx + w] for dy in range(3) for dx in range(3)])


@dataclass(frozen=True)
class Comparison:
    """How a test picture differs from a reference over the pixels both cover.

    ``silhouette_off``: pixels covered in exactly one of the two; ``silhouette_within_1px``: each of
    those lies within 1 px of the other's silhouette (a pixel with any coverage in the other picture
    is in its 3x3 neighbourhood);
    ``mean_delta_e``: mean CIEDE2000 over the pixels both cover; ``p95_shift_tolerant``: the 95th
    percentile of each such pixel's smallest CIEDE2000 to the reference's covered pixels in its 3x3
    neighbourhood; ``mean_delta_l``: mean L* of the test minus the reference's (positive: lighter).
    """

    covered: int
    silhouette_off: int
    silhouette_within_1px: bool
    mean_delta_e: float
    p95_shift_tolerant: float
    mean_delta_l: float
    delta_e: np.ndarray  # (H, W) CIEDE2000 per pixel, NaN where not both covered


def compare(reference: np.ndarray, test: np.ndarray) -> Comparison:
    """Compare two (H, W, 4) uint8 straight-alpha sRGB pictures; see :class:`Comparison`."""
    if reference.shape != test.shape or reference.shape[-1] != 4:
        raise ValueError(f"pictures differ in shape: {reference.shape} vs {test.shape} (both must be (H, W, 4))")
    ref_mask, test_mask = reference[..., 3] >= COVERED_ALPHA, test[..., 3] >= COVERED_ALPHA
    # "Near the other silhouette": any coverage of the other picture in the 3x3 neighbourhood, so a
    # stroke thinner than a pixel (half covered in one picture, a quarter in the other) counts as near.
    near_ref = _neighbours(reference[..., 3] > 0, False).any(0)
    near_test = _neighbours(test[..., 3] > 0, False).any(0)
    off = ref_mask ^ test_mask
    within = bool(np.all(~(test_mask & ~ref_mask) | near_ref) and np.all(~(ref_mask & ~test_mask) | near_test))
    both = ref_mask & test_mask
    ref_lab, test_lab = srgb8_to_lab(reference[..., :3]), srgb8_to_lab(test[..., :3])
    delta_e = np.where(both, ciede2000(ref_lab, test_lab), np.nan)
    # Shift tolerance: the test pixel against each covered reference pixel around it, the best match.
    around = ciede2000(_neighbours(ref_lab, 0.0), test_lab[None])
    around = np.where(_neighbours(ref_mask, False), around, np.inf).min(axis=0)
    count = int(both.sum())
    return Comparison(
        covered=count,
        silhouette_off=int(off.sum()),
        silhouette_within_1px=within,
        mean_delta_e=float(delta_e[both].mean()) if count else float("nan"),
        p95_shift_tolerant=float(np.percentile(around[both], 95)) if count else float("nan"),
        mean_delta_l=float((test_lab[..., 0] - ref_lab[..., 0])[both].mean()) if count else float("nan"),
        delta_e=delta_e,
    )


def difference_picture(
    reference: np.ndarray, test: np.ndarray, comparison: Comparison, scale: float = 10.0
) -> np.ndarray:
    """(H, 3W, 3) uint8: the reference, the test (both over mid grey) and a heat map of CIEDE2000
    (black 0, white ``scale`` and above; pixels covered by one picture only in magenta)."""
    grey = np.float64(0.5)

    def over_grey(picture: np.ndarray) -> np.ndarray:
        alpha = picture[..., 3:] / 255.0
        return np.round(picture[..., :3] * alpha + 255.0 * grey * (1.0 - alpha)).astype(np.uint8)

    heat = np.nan_to_num(comparison.delta_e / scale, nan=0.0).clip(0.0, 1.0)
    heat_rgb = np.stack([heat, heat**2, heat**4], -1)  # black, red, yellow, white as the difference grows
    off = (reference[..., 3] >= COVERED_ALPHA) ^ (test[..., 3] >= COVERED_ALPHA)
    heat_rgb[off] = (1.0, 0.0, 1.0)
    heat8 = np.round(heat_rgb * 255.0).astype(np.uint8)
    return np.concatenate([over_grey(reference), over_grey(test), heat8], axis=1)
