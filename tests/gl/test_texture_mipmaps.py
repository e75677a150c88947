"""A material texture's mip levels are made on the CPU and are what llvmpipe's glGenerateMipmap
makes: exactly for a linear texture, within two codes for an sRGB one."""

from __future__ import annotations

import ctypes
from types import SimpleNamespace

import numpy as np
import pytest

from skinrender.renderer.gpu_mesh import image_texture, write_levels
from skinrender.renderer.mipmaps import level_sizes, mip_chain
from skinrender.renderer.scene import TextureData

pytestmark = pytest.mark.gl

GL_TEXTURE_2D, GL_RGBA, GL_UNSIGNED_BYTE, GL_FLOAT = 0x0DE1, 0x1908, 0x1401, 0x1406
GL_TEXTURE_MAX_LEVEL, GL_RGBA32F, GL_SRGB8_ALPHA8 = 0x813D, 0x8814, 0x8C43
# llvmpipe's sRGB encoding is an approximation: its sRGB levels differ from the nearest codes by
# at most 2 on Fox's texture and 3 on noise (measured), 0.64 on average at worst.
SRGB_CODES = 3
SRGB_MEAN_CODES = 1.0


def _levels(ctx, texture) -> list[np.ndarray]:
    """Every level below the first, read back with glGetTexImage (moderngl reads only levels it
    generated itself)."""
    address = ctx.mglo._context.load_opengl_function("glGetTexImage")
    get = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_int, ctypes.c_uint, ctypes.c_uint, ctypes.c_void_p)(address)
    texture.use(location=ctx.default_texture_unit)
    out = []
    for level, (width, height) in enumerate(level_sizes(*texture.size), 1):
        pixels = np.empty((height, width, 4), np.uint8)
        get(GL_TEXTURE_2D, level, GL_RGBA, GL_UNSIGNED_BYTE, pixels.ctypes.data)
        out.append(pixels)
    return out


def _picture(height: int, width: int) -> np.ndarray:
    """Smooth gradients with noise on them, like a texture's photograph."""
    rng = np.random.default_rng(7)
    y, x = np.mgrid[0:height, 0:width]
    smooth = np.stack([x / width, y / height, (x + y) / (width + height), 1 - x / width], axis=-1) * 200
    return np.clip(smooth + rng.normal(0, 20, smooth.shape), 0, 255).astype(np.uint8)


@pytest.mark.parametrize("srgb", [True, False], ids=["srgb", "linear"])
@pytest.mark.parametrize("shape", [(256, 256), (100, 60), (1, 37)], ids=["square", "npot", "row"])
def test_uploaded_levels_are_the_cpu_chain_and_the_drivers(gl_ctx, srgb, shape):
    pixels = _picture(*shape)
    texture = image_texture(gl_ctx, TextureData(pixels, srgb))
    driver = gl_ctx.texture(shape[::-1], 4, pixels.tobytes(), internal_format=0x8C43 if srgb else 0x8058)
    driver.build_mipmaps()
    try:
        uploaded, generated = _levels(gl_ctx, texture), _levels(gl_ctx, driver)
        for mine, level in zip(mip_chain(pixels, srgb), uploaded, strict=True):
            assert np.array_equal(mine, level)
        for level, reference in zip(uploaded, generated, strict=True):
            difference = np.abs(level.astype(int) - reference.astype(int))
            if not srgb:
                assert not difference.any()
            assert difference.max() <= SRGB_CODES
            assert difference.mean() <= SRGB_MEAN_CODES
    finally:
        texture.release()
        driver.release()


@pytest.mark.parametrize("internal_format", [GL_SRGB8_ALPHA8, GL_RGBA32F], ids=["srgb8", "rgba32f"])
def test_levels_are_written_as_given_with_or_without_the_function_loader(gl_ctx, internal_format):
    # The equirect environment's chain stops above 1 x 1 (ibl.py): the chain must end where the
    # levels do, or GL would sample an incomplete texture as black.
    dtype, gl_type = (np.uint8, GL_UNSIGNED_BYTE) if internal_format == GL_SRGB8_ALPHA8 else (np.float32, GL_FLOAT)
    rng = np.random.default_rng(2)
    base = (rng.random((8, 16, 4)) * 255).astype(dtype)
    levels = [(rng.random((4 >> k, 8 >> k, 4)) * 255).astype(dtype) for k in range(2)]
    load = gl_ctx.mglo._context.load_opengl_function
    get_image = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_int, ctypes.c_uint, ctypes.c_uint, ctypes.c_void_p)(
        load("glGetTexImage")
    )
    get_parameter = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_uint, ctypes.POINTER(ctypes.c_int))(
        load("glGetTexParameteriv")
    )
    for context in (gl_ctx, SimpleNamespace(mglo=None)):  # the loader, then a moderngl without it
        data_type = "f1" if dtype == np.uint8 else "f4"
        texture = gl_ctx.texture((16, 8), 4, base.tobytes(), dtype=data_type, internal_format=internal_format)
        try:
            write_levels(context, texture, levels, internal_format)
            texture.use(location=gl_ctx.default_texture_unit)
            top = ctypes.c_int()
            get_parameter(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, ctypes.byref(top))
            assert top.value == len(levels)
            for level, expected in enumerate(levels, 1):
                read = np.empty_like(expected)
                get_image(GL_TEXTURE_2D, level, GL_RGBA, gl_type, read.ctypes.data)
                np.testing.assert_array_equal(read, expected)
        finally:
            texture.release()
