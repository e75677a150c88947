"""Anisotropic filtering of mipmapped textures: a checker floor seen at a grazing angle keeps its
detail far off with --anisotropy 16, where plain trilinear filtering (--anisotropy 1) washes it
out to grey; the default is the driver's most, up to 16, on a GPU and off on software GL."""

from __future__ import annotations

import numpy as np
import pytest
from panels import PanelRenderer

from fixtures import builders
from fixtures.materials import panel
from skinrender.gltf import load_asset

pytestmark = pytest.mark.gl

SIZE = 96
TILES = 64  # checker squares across the panel


def checker(texels: int = 256, squares: int = 16) -> np.ndarray:
    """(texels, texels, 4) uint8: black and white squares, ``squares`` across."""
    i = np.arange(texels) * squares // texels
    value = np.where((i[:, None] + i[None, :]) % 2 == 0, 255, 0).astype(np.uint8)
    return np.stack([value, value, value, np.full_like(value, 255)], axis=-1)


def floor_matrix() -> np.ndarray:
    """The panel laid flat as a floor 0.3 below the camera's eye, facing up, its top edge away:
    from 1.5 to 7.5 in front of the camera, so the image's upper floor rows graze it at 2 to 5 degrees."""
    tilt = np.array([[1, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]])  # -90 deg about +X: +y -> -z
    scale = np.diag([3.0, 3.0, 1.0, 1.0])
    move = np.eye(4)
    move[:3, 3] = (0.0, -0.3, -1.5)
    return (move @ tilt @ scale).astype(np.float32)


@pytest.fixture
def floor(tmp_path):
    doc, blob = panel(
        {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
        [checker()],
        uv0=((0.0, TILES / 16), (0.0, TILES / 16)),
    )
    return load_asset(builders.save_dict(doc, blob, tmp_path, "floor", "glb"))


def far_detail(rgba: np.ndarray) -> float:
    """Mean absolute difference between neighbouring columns (in sRGB 8-bit steps) in the rows
    showing the far floor: the checker's detail that filtering kept."""
    rows = rgba[..., 0].astype(np.float64)
    drawn = np.flatnonzero(rgba[..., 3].min(axis=1) > 0)  # rows the floor fills edge to edge
    far = rows[drawn[: max(4, len(drawn) // 2)]]  # the far half of them, top first
    return float(np.abs(np.diff(far, axis=1)).mean())


def test_anisotropic_filtering_is_sharper_at_a_grazing_angle(gl_ctx, floor):
    if gl_ctx.max_anisotropy < 16:
        pytest.skip(f"the driver filters at most {gl_ctx.max_anisotropy:g}x anisotropically")
    detail, chosen = {}, {}
    for anisotropy in (1, 16, None):
        with PanelRenderer(
            gl_ctx, SIZE, shade="unlit", output="srgb8", anisotropy=anisotropy, background=(0, 0, 0, 0)
        ) as draw:
            detail[anisotropy] = far_detail(draw.asset(floor, floor_matrix()))
            chosen[anisotropy] = draw.renderer.anisotropy
    assert detail[16] > 2.0 and detail[16] > 4.0 * detail[1]  # trilinear has washed it out to grey
    # The default: the driver's most, up to 16, on a GPU; off on a software rasteriser (its cost).
    software = any(name in gl_ctx.info["GL_RENDERER"].lower() for name in ("llvmpipe", "softpipe", "swrast"))
    assert chosen[None] == (1 if software else 16)
    assert detail[None] == detail[int(chosen[None])]


def test_anisotropy_leaves_a_head_on_texture_as_it_is(gl_ctx, floor):
    # Texels magnified head-on: no footprint to stretch, so 16 gives what 1 gives.
    images = []
    for anisotropy in (1, 16):
        with PanelRenderer(
            gl_ctx, SIZE, shade="unlit", output="srgb8", anisotropy=anisotropy, background=(0, 0, 0, 0)
        ) as draw:
            images.append(draw.asset(floor, np.diag([0.25, 0.25, 1.0, 1.0]).astype(np.float32)))
    assert np.abs(images[0].astype(int) - images[1]).max() <= 1


NEAREST_MIPMAP_LINEAR, LINEAR, NEAREST = 9986, 9729, 9728


def _sampled_floor(tmp_path, sampler: dict):
    doc, blob = panel(
        {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
        [checker()],
        samplers=[sampler],
        uv0=((0.0, TILES / 16), (0.0, TILES / 16)),
    )
    return load_asset(builders.save_dict(doc, blob, tmp_path, "floor", "glb"))


def _floor_images(gl_ctx, asset) -> dict[int, np.ndarray]:
    images = {}
    for anisotropy in (1, 16):
        with PanelRenderer(
            gl_ctx, SIZE, shade="unlit", output="srgb8", anisotropy=anisotropy, background=(0, 0, 0, 0)
        ) as draw:
            images[anisotropy] = draw.asset(asset, floor_matrix())
    return images


def test_a_nearest_mip_sampler_that_magnifies_linearly_is_filtered_anisotropically(gl_ctx, tmp_path):
    # CesiumMan's sampler: as the Sample Viewer, its far detail is kept, not washed out or stepped
    if gl_ctx.max_anisotropy < 16:
        pytest.skip(f"the driver filters at most {gl_ctx.max_anisotropy:g}x anisotropically")
    images = _floor_images(gl_ctx, _sampled_floor(tmp_path, {"minFilter": NEAREST_MIPMAP_LINEAR, "magFilter": LINEAR}))
    # nearest within a level steps less than trilinear washes out: 2x, where trilinear's floor keeps 4x
    assert far_detail(images[16]) > 2.0 and far_detail(images[16]) > 2.0 * far_detail(images[1])


def test_a_sampler_that_magnifies_nearest_keeps_its_filtering_at_any_anisotropy(gl_ctx, tmp_path):
    images = _floor_images(gl_ctx, _sampled_floor(tmp_path, {"minFilter": NEAREST_MIPMAP_LINEAR, "magFilter": NEAREST}))
    assert np.array_equal(images[1], images[16])
