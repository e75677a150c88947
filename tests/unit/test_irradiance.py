"""The environment's irradiance is within 1 % of the brute-force integral of the whole map, on the
studio, on a small sun over a dim sky and on a uniform map (issue 22), where 9 spherical harmonics
were not."""

from __future__ import annotations

import numpy as np
import pytest

from skinrender.renderer.environment import equirect_directions, studio_environment
from skinrender.renderer.prefilter import downsample_to, irradiance_cube, prefilter, sample_cube

SUN = np.array([0.3, 0.5, -0.6]) / np.linalg.norm([0.3, 0.5, -0.6])


def solid_angles(height: int, width: int) -> np.ndarray:
    edges = np.cos(np.arange(height + 1) / height * np.pi)
    return np.broadcast_to(((edges[:-1] - edges[1:]) * (2.0 * np.pi / width))[:, None], (height, width))


def brute_force(radiance: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """E(n) = sum over every pixel of L(w) max(0, n.w) dOmega, in float64."""
    height, width = radiance.shape[:2]
    directions = equirect_directions(height, width).reshape(-1, 3)
    power = (radiance.astype(np.float64) * solid_angles(height, width)[..., None]).reshape(-1, 3)
    return np.concatenate(
        [np.maximum(chunk @ directions.T, 0.0) @ power for chunk in np.array_split(normals, len(normals) // 250 + 1)]
    )


def sphere_of_normals(count: int) -> np.ndarray:
    """(count, 3) unit normals spread evenly over the sphere (a Fibonacci lattice)."""
    i = np.arange(count) + 0.5
    y = 1.0 - 2.0 * i / count
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    r = np.sqrt(1.0 - y * y)
    return np.stack([r * np.cos(phi), y, r * np.sin(phi)], axis=-1)


def sun_map(height: int = 256) -> np.ndarray:
    """A sun disc of radiance 1e4 covering 0.1 % of the sphere over a sky of radiance 1."""
    inside = equirect_directions(height, 2 * height) @ SUN > 1.0 - 0.002  # cap area 2 pi (1 - cos) = 0.1 % of 4 pi
    return np.where(inside[..., None], 1e4, 1.0).astype(np.float32) * np.ones(3, np.float32)


def terminator_normals(count: int) -> np.ndarray:
    """Normals within 9 degrees of the sun's horizon, where E bends sharpest."""
    rng = np.random.default_rng(2)
    t = rng.normal(size=(count, 3))
    t -= (t @ SUN)[:, None] * SUN
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    angle = rng.uniform(-0.15, 0.15, count)[:, None]
    return t * np.cos(angle) + SUN * np.sin(angle)


def nine_term_sh(radiance: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """E(n) from the map's 9-coefficient spherical-harmonic projection (Ramamoorthi & Hanrahan
    2001), the diffuse light before issue 22, from its 128-column copy as then."""
    small = downsample_to(radiance, 128)
    height, width = small.shape[:2]

    def basis(d: np.ndarray) -> np.ndarray:
        x, y, z = d[..., 0], d[..., 1], d[..., 2]
        polynomial = [np.ones_like(x), y, z, x, x * y, y * z, 3 * z * z - 1, x * z, x * x - y * y]
        constants = [0.282095, 0.488603, 0.488603, 0.488603, 1.092548, 1.092548, 0.315392, 1.092548, 0.546274]
        return np.stack([c * p for c, p in zip(constants, polynomial)], axis=-1)

    weights = basis(equirect_directions(height, width)) * solid_angles(height, width)[..., None]
    coefficients = np.einsum("hwk,hwc->kc", weights, small.astype(np.float64))
    lobe = np.array([np.pi] + [2 * np.pi / 3] * 3 + [np.pi / 4] * 5)  # A_l of the clamped cosine
    return basis(normals) @ (coefficients * lobe[:, None])


def relative_error(radiance: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """|E - E_ref| / E_ref of the shipped path (prefilter, then a seamless cube lookup) and of 9-term SH."""
    reference = brute_force(radiance, normals)
    cube = prefilter(radiance).irradiance
    new = np.abs(np.pi * sample_cube(cube, normals) - reference) / reference
    old = np.abs(nine_term_sh(radiance, normals) - reference) / reference
    return new, old


@pytest.mark.parametrize("name", ["studio", "sun"])
def test_irradiance_is_within_one_percent_of_the_brute_force_integral(name):
    radiance = studio_environment() if name == "studio" else sun_map()
    normals = sphere_of_normals(2000)
    if name == "sun":
        normals = np.concatenate([normals, terminator_normals(500)])
    new, old = relative_error(radiance, normals)
    assert new.max() < 0.01 and new.mean() < 0.001, (new.max(), new.mean())
    if name == "sun":
        assert old.max() > 0.02  # the test's power: the 9-term SH misses by far more on this map


def test_a_uniform_map_gives_pi_times_its_radiance():
    radiance = np.full((512, 1024, 3), [0.25, 1.0, 4.0], np.float32)
    cube = irradiance_cube(downsample_to(radiance, 512))
    e = np.pi * sample_cube(cube, sphere_of_normals(500))
    np.testing.assert_allclose(e, np.broadcast_to(np.pi * radiance[0, 0], e.shape), rtol=1e-4)
