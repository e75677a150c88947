"""The mip chain filters a small bright light like the Khronos sample viewer (issue 22): five levels
at roughness 0, 0.25, .., 1 read at lod = roughness x 4, so at every roughness it blends the same two
GGX lobes as the reference, whose peak it then matches."""

from __future__ import annotations

import numpy as np
import pytest

from skinrender.renderer.environment import equirect_directions
from skinrender.renderer.prefilter import chain_level, prefilter, specular_at

LIGHT = np.array([0.3, 0.5, -0.6]) / np.linalg.norm([0.3, 0.5, -0.6])
SKY, BRIGHT = 1.0, 1e4
HEIGHT = 256


@pytest.fixture(scope="module")
def levels():
    """The prefiltered chain of a light of 1 degree radius over a uniform sky."""
    return prefilter(light_map()).specular


def light_map() -> np.ndarray:
    inside = equirect_directions(HEIGHT, 2 * HEIGHT) @ LIGHT > np.cos(np.radians(1.0))
    return np.where(inside[..., None], BRIGHT, SKY).astype(np.float32) * np.ones(3, np.float32)


def exact_peak(roughness: float) -> float:
    """The light's GGX-prefiltered radiance seen straight along it (N = V = R), over the sky:
    sum of L D(h) n.l dOmega over the light's pixels / the integral of D(h) n.l."""
    if roughness == 0.0:
        return BRIGHT - SKY  # a mirror shows the light itself
    alpha2 = roughness**4

    def ggx(cos_h: np.ndarray) -> np.ndarray:
        return alpha2 / (np.pi * ((alpha2 - 1.0) * cos_h**2 + 1.0) ** 2)

    directions = equirect_directions(HEIGHT, 2 * HEIGHT)
    edges = np.cos(np.arange(HEIGHT + 1) / HEIGHT * np.pi)
    solid_angle = np.broadcast_to(((edges[:-1] - edges[1:]) * (np.pi / HEIGHT))[:, None], directions.shape[:2])
    inside = directions @ LIGHT > np.cos(np.radians(1.0))
    towards = directions[inside]
    n_dot_l = towards @ LIGHT
    half = (towards + LIGHT) / np.linalg.norm(towards + LIGHT, axis=-1, keepdims=True)
    lit = np.sum((BRIGHT - SKY) * ggx(half @ LIGHT) * n_dot_l * solid_angle[inside])
    theta = (np.arange(100000) + 0.5) / 100000 * (np.pi / 2)  # the normalisation, over the hemisphere
    total = np.sum(ggx(np.cos(theta / 2)) * np.cos(theta) * 2 * np.pi * np.sin(theta)) * (np.pi / 2 / 100000)
    return float(lit / total)


def reference_peak(roughness: float) -> float:
    """The sample viewer's lookup: levels at roughness k / 4, trilinear at lod = 4 roughness."""
    lod = 4.0 * roughness
    low = min(int(lod), 3)
    return (1.0 - (lod - low)) * exact_peak(low / 4.0) + (lod - low) * exact_peak((low + 1) / 4.0)


def test_the_chain_has_the_sample_viewers_levels_and_lod_mapping(levels):
    assert len(levels) == 5
    assert [level.shape[1] for level in levels] == [512, 256, 128, 64, 32]
    for roughness, expected in ((0.0, (0, 0.0)), (0.3, (1, 0.2)), (0.5, (2, 0.0)), (0.9, (3, 0.6)), (1.0, (4, 0.0))):
        level, fraction = chain_level(levels, roughness)
        assert level == expected[0] and fraction == pytest.approx(expected[1])


@pytest.mark.parametrize("roughness", [0.3, 0.4, 0.5, 0.6, 0.7, 0.9])
def test_a_small_light_at_mid_roughness_peaks_as_in_the_reference(levels, roughness):
    # Six levels 0.2 apart peaked from 0.39 to 1.40 times the reference's lookup over these
    # roughnesses (blending other lobes); now within the prefilter's own error of it.
    ours = float(specular_at(levels, roughness, LIGHT[None])[0, 0]) - SKY
    assert ours / reference_peak(roughness) == pytest.approx(1.0, abs=0.2)
