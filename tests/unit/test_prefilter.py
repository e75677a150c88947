"""Prefiltered image-based light: the irradiance cube, the GGX mip chain, the BRDF table, the cache."""

from __future__ import annotations

import itertools
import os

import numpy as np
import pytest

from skinrender.renderer import prefilter
from skinrender.renderer.environment import (
    cube_directions,
    direction_to_uv,
    equirect_directions,
    studio_environment,
)
from skinrender.renderer.prefilter import (
    BASE_WIDTH,
    LUT_SIZE,
    SPECULAR_LEVELS,
    brdf_lut,
    brdf_row,
    downsample_to,
    environment_key,
    irradiance_cube,
    sample_cube,
    sample_equirect,
    smith_ggx_visibility,
    specular_at,
    split_sum_brdf,
)


def unit_vectors(count: int, seed: int = 0) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(count, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def test_equirect_directions_and_uv_are_inverse_and_follow_the_documented_layout():
    d = equirect_directions(8, 16)
    u, v = direction_to_uv(d)
    np.testing.assert_allclose(u, ((np.arange(16) + 0.5) / 16)[None, :].repeat(8, 0), atol=1e-12)
    np.testing.assert_allclose(v, ((np.arange(8) + 0.5) / 8)[:, None].repeat(16, 1), atol=1e-12)
    # Middle column looks along -z, three quarters along +x; the top row is near +y.
    np.testing.assert_allclose(
        direction_to_uv(np.array([[0, 0, -1.0], [1.0, 0, 0], [-1.0, 0, 0]]))[0], [0.5, 0.75, 0.25]
    )
    assert d[0, 0, 1] > 0.98


def cube_texel(d: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(face, row, column) a GL cube map samples along unit directions: the spec's table of major
    axes (sc, tc, ma per face), written out independently of environment.py's."""
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    table = [(-z, -y, x), (z, -y, -x), (x, z, y), (x, -z, -y), (x, -y, z), (-x, -y, -z)]
    face = np.where(
        (np.abs(x) >= np.abs(y)) & (np.abs(x) >= np.abs(z)),
        np.where(x > 0, 0, 1),
        np.where(np.abs(y) >= np.abs(z), np.where(y > 0, 2, 3), np.where(z > 0, 4, 5)),
    )
    sc, tc, ma = (np.choose(face, [row[k] for row in table]) for k in range(3))
    s, t = (sc / ma + 1) / 2, (tc / ma + 1) / 2
    return face, np.minimum(t * size, size - 1).astype(int), np.minimum(s * size, size - 1).astype(int)


def test_cube_directions_are_where_gl_samples_each_texel():
    size = 8
    directions = cube_directions(size)
    assert directions.shape == (6, size, size, 3)
    np.testing.assert_allclose(np.linalg.norm(directions, axis=-1), 1.0)
    face, row, column = cube_texel(directions.reshape(-1, 3), size)
    expected = np.indices((6, size, size)).reshape(3, -1)
    np.testing.assert_array_equal(np.stack([face, row, column]), expected)
    # Face centres on the axes, in GL's order +x, -x, +y, -y, +z, -z.
    centres = cube_directions(2).mean(axis=(1, 2))
    np.testing.assert_allclose(
        centres / np.linalg.norm(centres, axis=-1, keepdims=True),
        np.vstack([np.eye(3), -np.eye(3)])[[0, 3, 1, 4, 2, 5]],
        atol=1e-12,
    )


def test_specular_at_a_roughness_blends_the_two_levels_beside_it():
    levels = prefilter.prefiltered_environment(("studio",)).specular
    d = unit_vectors(500, seed=3)
    step = 1.0 / (len(levels) - 1)
    for k in (0, 2, len(levels) - 1):  # on a level: that level's bilinear lookup, exactly
        np.testing.assert_allclose(specular_at(levels, k * step, d), sample_equirect(levels[k], d), rtol=1e-6)
    quarter = specular_at(levels, 1.25 * step, d)
    np.testing.assert_allclose(
        quarter, 0.75 * sample_equirect(levels[1], d) + 0.25 * sample_equirect(levels[2], d), rtol=1e-5
    )
    np.testing.assert_allclose(specular_at(levels, 7.0, d), sample_equirect(levels[-1], d), rtol=1e-6)  # clamped


def test_the_irradiance_of_a_constant_environment_is_that_constant():
    colour = np.array([0.2, 0.5, 0.7], np.float32)
    cube = irradiance_cube(np.broadcast_to(colour, (64, 128, 3)))
    # A white Lambert surface under uniform radiance L reflects exactly L, whatever its normal.
    np.testing.assert_allclose(cube, np.broadcast_to(colour, cube.shape), rtol=1e-5)
    np.testing.assert_allclose(sample_cube(cube, unit_vectors(50)), np.broadcast_to(colour, (50, 3)), rtol=1e-5)


def test_the_irradiance_of_a_linear_environment_matches_the_cosine_integral():
    # L(w) = a + b (w . d): E(n) = a pi + b (2 pi / 3) (n . d), so E / pi = a + (2 / 3) b (n . d).
    a, b, d = 0.6, 0.3, np.array([0.48, 0.6, 0.64])
    radiance = a + b * (equirect_directions(128, 256) @ d)
    cube = irradiance_cube(np.repeat(radiance[..., None], 3, axis=-1).astype(np.float32))
    normals = unit_vectors(40, seed=1)
    np.testing.assert_allclose(sample_cube(cube, normals)[:, 0], a + 2.0 / 3.0 * b * normals @ d, rtol=2e-3)


def test_a_cube_lookup_is_bilinear_within_a_face_and_continuous_across_its_edges():
    size = 8
    directions = cube_directions(size)
    cube = directions @ np.array([0.3, -0.5, 0.8]) + 2.0  # smooth in direction: a lookup must be too
    np.testing.assert_allclose(sample_cube(cube[..., None], directions)[..., 0], cube, rtol=1e-6)  # texel centres
    # Directions all over the sphere, edges and corners included: within bilinear filtering's own
    # error (largest at corners, where three texels stand for four; a wrong face would be off by ~1).
    path = unit_vectors(20000, seed=3)
    values = sample_cube(cube[..., None], path)[..., 0]
    np.testing.assert_allclose(values, path @ np.array([0.3, -0.5, 0.8]) + 2.0, atol=0.03)


def test_prefiltering_a_constant_environment_leaves_it_constant_at_every_roughness():
    result = prefilter.prefilter(np.full((64, 128, 3), 0.8, np.float32))
    assert len(result.specular) == SPECULAR_LEVELS
    for level, image in enumerate(result.specular):
        assert image.shape == (BASE_WIDTH // 2 >> level, BASE_WIDTH >> level, 3) and image.dtype == np.float32
        np.testing.assert_allclose(image, 0.8, rtol=1e-4)
    np.testing.assert_allclose(sample_cube(result.irradiance, unit_vectors(10)), 0.8, rtol=1e-5)


def test_rougher_levels_spread_a_bright_spot_around_its_direction():
    spot = np.array([0.6, 0.0, -0.8])
    directions = equirect_directions(256, 512)
    radiance = np.where((directions @ spot > np.cos(np.radians(3.0)))[..., None], 50.0, 0.1).astype(np.float32)
    levels = prefilter.prefilter(np.repeat(radiance, 3, axis=-1)).specular
    peaks = [level[..., 0].max() for level in levels]
    assert all(earlier > later for earlier, later in itertools.pairwise(peaks))  # blurrier, dimmer peaks
    for image in levels[1:]:
        row, column = np.unravel_index(image[..., 0].argmax(), image.shape[:2])
        brightest = equirect_directions(*image.shape[:2])[row, column]
        texel_degrees = 360.0 / image.shape[1]
        assert brightest @ spot > np.cos(np.radians(1.5 * texel_degrees))  # the lobe stays centred on the spot

    # Spreading conserves light: the solid-angle-weighted mean stays within a few per cent.
    def mean(image):
        weights = np.sin((np.arange(image.shape[0]) + 0.5) / image.shape[0] * np.pi)[:, None]
        return (image[..., 0] * weights).sum() / (weights.sum() * image.shape[1])

    assert mean(levels[-1]) == pytest.approx(mean(levels[0]), rel=0.05)


def test_downsampling_a_2k_map_box_filters_by_whole_blocks():
    image = np.random.default_rng(2).random((1024, 2048, 3)).astype(np.float32)
    small = downsample_to(image, BASE_WIDTH)
    assert small.shape == (256, 512, 3)
    np.testing.assert_allclose(small[3, 7], image[12:16, 28:32].mean(axis=(0, 1)), rtol=1e-5)
    assert downsample_to(np.ones((100, 200, 3), np.float32), BASE_WIDTH).shape == (256, 512, 3)  # odd sizes resampled


def uniform_hemisphere_estimate(n_dot_v: float, roughness: float, count: int = 400_000) -> np.ndarray:
    """Scale and bias of F0 by uniform sampling of l: an estimator independent of GGX sampling."""
    rng = np.random.default_rng(3)
    z = rng.random(count)
    phi = 2 * np.pi * rng.random(count)
    r = np.sqrt(1 - z * z)
    l_dir = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)
    v = np.array([np.sqrt(1 - n_dot_v**2), 0.0, n_dot_v])
    h = l_dir + v
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    alpha = roughness**2
    d = alpha**2 / (np.pi * ((alpha**2 - 1) * h[:, 2] ** 2 + 1) ** 2)
    brdf = d * smith_ggx_visibility(n_dot_v, z, alpha) * z * (2 * np.pi)  # f n.l / pdf, pdf = 1 / 2 pi
    fresnel = (1 - h @ v) ** 5
    return np.array([((1 - fresnel) * brdf).mean(), (fresnel * brdf).mean()])


@pytest.mark.parametrize(("n_dot_v", "roughness"), [(0.9, 0.5), (0.3, 0.5), (0.7, 0.8), (0.2, 1.0)])
def test_brdf_lut_matches_an_independent_monte_carlo_estimate(n_dot_v, roughness):
    np.testing.assert_allclose(
        split_sum_brdf(np.array([n_dot_v]), roughness)[0],
        uniform_hemisphere_estimate(n_dot_v, roughness),
        rtol=0.03,
        atol=2e-3,
    )


def test_brdf_lut_known_points():
    # Roughness 1 facing the viewer: D = 1 / pi, V = 0.5 / (1 + n.l), so scale + bias is
    # 2 pi / pi * 0.5 * integral of mu / (1 + mu) over [0, 1] = 1 - ln 2; v.h near 1 leaves no bias.
    scale, bias = split_sum_brdf(np.array([1.0]), 1.0, samples=4096)[0]
    assert scale + bias == pytest.approx(1.0 - np.log(2.0), rel=0.01)
    assert bias < 0.003
    # A mirror reflects all the light, split by Schlick's Fresnel: scale 1 - (1 - n.v)^5, bias (1 - n.v)^5.
    n_dot_v = np.array([0.2, 0.6, 1.0])
    fresnel = (1.0 - n_dot_v) ** 5
    np.testing.assert_allclose(split_sum_brdf(n_dot_v, 0.0), np.stack([1.0 - fresnel, fresnel], -1), atol=1e-3)


@pytest.mark.parametrize("roughness", [0.0, 0.004, 0.3, 0.5 + 0.5 / LUT_SIZE, 0.77, 1.0])
def test_brdf_row_is_the_tables_bilinear_lookup_at_one_roughness(roughness):
    lut = brdf_lut()
    # A bilinear, clamp-to-edge lookup at every column centre, written out here: the column weights
    # are 0 or 1 there, so only the rows blend.
    y = min(max(roughness * LUT_SIZE - 0.5, 0.0), LUT_SIZE - 1.0)
    below, above = int(np.floor(y)), min(int(np.floor(y)) + 1, LUT_SIZE - 1)
    expected = lut[below] + (lut[above] - lut[below]) * (y - below)
    np.testing.assert_allclose(brdf_row(lut, roughness), expected, rtol=1e-6, atol=1e-7)


def test_brdf_lut_layout_rows_are_roughness_columns_are_n_dot_v():
    lut = brdf_lut()
    assert lut.shape == (64, 64, 2) and lut.dtype == np.float32
    np.testing.assert_allclose(lut[40, 10], split_sum_brdf(np.array([10.5 / 64]), 40.5 / 64)[0], rtol=1e-5)
    assert brdf_lut() is lut  # computed once per process


def test_environment_key_names_the_file_version(tmp_path):
    path = tmp_path / "a.hdr"
    path.write_bytes(b"x")
    first = environment_key(path)
    os.utime(path, ns=(1, 2_000_000_000))
    assert environment_key(path) != first and environment_key(None) == ("studio",)


def test_the_studio_is_prefiltered_once_per_process_and_is_neutral_and_lit_from_above():
    assert prefilter.prefiltered_environment(("studio",)) is prefilter.prefiltered_environment(("studio",))
    studio = studio_environment()
    assert studio.shape == (256, 512, 3) and np.isfinite(studio).all() and studio.min() > 0
    np.testing.assert_array_equal(studio[..., 0], studio[..., 2])  # no colour cast
    cube = prefilter.prefiltered_environment(("studio",)).irradiance
    up, down = sample_cube(cube, np.array([[0, 1.0, 0], [0, -1.0, 0]]))[:, 0]
    assert up > 4 * down


def test_radiance_too_large_to_filter_is_a_clear_error_and_the_largest_allowed_filters_to_finite_light(tmp_path):
    import OpenEXR

    from skinrender.errors import EnvironmentFileError
    from skinrender.renderer.environment import MAX_RADIANCE

    rgb = np.full((256, 512, 3), 0.5, np.float32)
    rgb[100:110, 200:220] = 3e38  # finite float32 texels whose sums overflow (warnings are errors here)
    path = tmp_path / "hot.exr"
    OpenEXR.File({"type": OpenEXR.scanlineimage}, {"RGB": rgb}).write(str(path))
    with pytest.raises(EnvironmentFileError, match=r"hot\.exr: holds values up to 3e\+38, too large to filter"):
        prefilter.prefiltered_environment(environment_key(path))
    rgb[100:110, 200:220] = MAX_RADIANCE
    light = prefilter.prefilter(rgb)
    assert all(np.isfinite(level).all() for level in light.specular) and np.isfinite(light.irradiance).all()
    assert light.specular[0].max() > 1e18  # the bright patch survives: not a black environment
