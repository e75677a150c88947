"""One uploaded mesh: its vertex and index buffers, morph texture and vertex arrays (GL half)."""

from __future__ import annotations

import ctypes
from collections.abc import Sequence

import moderngl
import numpy as np

from skinrender.renderer.mipmaps import mip_chain
from skinrender.renderer.packing import ATTRIBUTE_FORMATS, joint_influences, morph_to_texture_data, pack_vertex_data
from skinrender.renderer.scene import REPEAT, MeshData, TextureData


def data_texture(ctx: moderngl.Context, texels: np.ndarray, components: int) -> moderngl.Texture:
    """A float32 texture read with texelFetch only: no filtering, no mipmaps."""
    height, width = texels.shape[:2]
    texture = ctx.texture((width, height), components, np.ascontiguousarray(texels).tobytes(), dtype="f4")
    texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
    return texture


class GrowingDataTexture:
    """A float data texture rewritten every frame; reallocated only when the data outgrows it.

    Data narrower than ``width`` must fit in one row, so the shader's wrap at the texture width
    and the layout of the data agree.
    """

    def __init__(self, ctx: moderngl.Context, components: int, width: int) -> None:
        self._ctx = ctx
        self._components = components
        self._width = width
        self.texture: moderngl.Texture | None = None

    def write(self, texels: np.ndarray) -> moderngl.Texture:
        """texels : (H, W, components) float32 with W == width, or H == 1 and W <= width; returns
        the texture that now holds them."""
        height, width = texels.shape[:2]
        if height > 1 and width != self._width:
            raise ValueError(f"{height} rows of {width} texels; rows must be {self._width} wide")
        texture = self.texture
        if texture is None or texture.height < height:
            if texture is not None:
                texture.release()
            self.texture = texture = self._ctx.texture((self._width, height), self._components, dtype="f4")
            texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
        texture.write(np.ascontiguousarray(texels, dtype=np.float32).tobytes(), viewport=(0, 0, width, height))
        return texture

    def release(self) -> None:
        if self.texture is not None:
            self.texture.release()
            self.texture = None


def image_texture(ctx: moderngl.Context, data: TextureData, anisotropy: float = 1.0) -> moderngl.Texture:
    """A material texture: SRGB8_ALPHA8 for colour (sampling decodes to linear), RGBA8 otherwise.
    A mipmapped one that magnifies with LINEAR (the default, LINEAR_MIPMAP_LINEAR, and the
    NEAREST_MIPMAP_* minifications many exporters write) filters anisotropically with up to
    ``anisotropy`` samples (1: off), as the Khronos Sample Viewer does for every mipmapped texture;
    drivers then filter within each level as they see fit (GL leaves it to them), smoothly on
    llvmpipe and SwiftShader alike. A sampler that magnifies with NEAREST (pixel art, lookup
    tables) keeps exactly the filtering it names: drivers may replace every filter by their
    anisotropic one, magnification included (llvmpipe does).

    The mip chain is made on the CPU (:mod:`skinrender.renderer.mipmaps`): llvmpipe would
    generate its mipmap code again in every process. Rows are uploaded top row first, so texture
    coordinate v = 0 is the image's top row, as glTF defines it. moderngl offers only repeat or
    clamp: a MIRRORED_REPEAT axis is clamped here and folded in the shader (material.glsl), which
    gives the same texels, filtering included.
    """
    pixels = np.ascontiguousarray(data.pixels, dtype=np.uint8)
    if pixels.ndim != 3 or pixels.shape[2] != 4:
        raise ValueError(f"texture pixels must be (H, W, 4) uint8, got {pixels.shape}")
    height, width = pixels.shape[:2]
    internal_format = 0x8C43 if data.srgb else 0x8058  # GL_SRGB8_ALPHA8, GL_RGBA8
    texture = ctx.texture((width, height), 4, pixels.tobytes(), internal_format=internal_format)
    texture.repeat_x = data.wrap_s == REPEAT
    texture.repeat_y = data.wrap_t == REPEAT
    magnify = moderngl.NEAREST if data.mag_filter == moderngl.NEAREST else moderngl.LINEAR
    minify = moderngl.LINEAR_MIPMAP_LINEAR if data.min_filter is None else data.min_filter  # GL enums as in glTF
    if minify not in (moderngl.NEAREST, moderngl.LINEAR):
        write_levels(ctx, texture, mip_chain(pixels, data.srgb), internal_format)
        if magnify == moderngl.LINEAR:
            texture.anisotropy = anisotropy
    texture.filter = (minify, magnify)
    return texture


GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, GL_RGBA = 0x0DE1, 0x813D, 0x1908
GL_TYPES = {np.dtype(np.uint8): 0x1401, np.dtype(np.float32): 0x1406}  # GL_UNSIGNED_BYTE, GL_FLOAT
_TEX_IMAGE_2D = ctypes.CFUNCTYPE(
    None,
    ctypes.c_uint,
    ctypes.c_int,
    ctypes.c_int,
    ctypes.c_int,
    ctypes.c_int,
    ctypes.c_int,
    ctypes.c_uint,
    ctypes.c_uint,
    ctypes.c_void_p,
)
_TEX_PARAMETER_I = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_uint, ctypes.c_int)


def write_levels(
    ctx: moderngl.Context, texture: moderngl.Texture, levels: Sequence[np.ndarray], internal_format: int
) -> None:
    """Give ``texture`` the mip levels below its first: ``levels``, level 1 first, each (h, w, 4)
    uint8 or float32 (GL_RGBA data of ``internal_format``); the chain ends with them
    (GL_TEXTURE_MAX_LEVEL), down to 1 x 1 or not.

    moderngl writes only levels that exist, and allocating them with ``build_mipmaps`` makes
    llvmpipe generate its mipmap code (0.05 - 0.1 s in every process) for levels that are then
    overwritten: each is allocated and written with glTexImage2D instead, on the unit moderngl binds
    its own uploads to. Where the context's function loader is not at hand (another moderngl),
    ``build_mipmaps`` allocates them and moderngl writes them: the same levels either way.
    """
    load = getattr(getattr(ctx.mglo, "_context", None), "load_opengl_function", None)
    image_address = load("glTexImage2D") if load is not None else 0
    parameter_address = load("glTexParameteri") if load is not None else 0
    if not (image_address and parameter_address):
        texture.build_mipmaps(0, len(levels))
        for level, image in enumerate(levels, 1):
            texture.write(np.ascontiguousarray(image).tobytes(), level=level)
        return
    tex_image_2d, tex_parameter_i = _TEX_IMAGE_2D(image_address), _TEX_PARAMETER_I(parameter_address)
    texture.use(location=ctx.default_texture_unit)
    for level, image in enumerate(levels, 1):
        data = np.ascontiguousarray(image)
        height, width = data.shape[:2]
        tex_image_2d(
            GL_TEXTURE_2D, level, internal_format, width, height, 0, GL_RGBA, GL_TYPES[data.dtype], data.ctypes.data
        )
    tex_parameter_i(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, len(levels))


class GpuMesh:
    """Buffers of one MeshData; vertex arrays are built per program on first use."""

    def __init__(self, ctx: moderngl.Context, mesh: MeshData, row_width: int) -> None:
        self.mesh = mesh
        self.vertex_count = len(mesh.positions)
        self.index_count = len(mesh.indices)
        self.target_count = 0 if mesh.morph_positions is None else int(mesh.morph_positions.shape[0])
        # Matrices this mesh reads from its draw's offset on: 1 (rigid) or the highest joint + 1.
        self.matrices_needed = (
            int(mesh.joints.max()) + 1 if mesh.joints is not None and joint_influences(mesh) and mesh.joints.size else 1
        )
        self._ctx = ctx
        self._buffers = {name: ctx.buffer(array.tobytes()) for name, array in pack_vertex_data(mesh).items()}
        indices = np.ascontiguousarray(mesh.indices, dtype=np.uint32)
        self._indices = ctx.buffer(indices.tobytes())
        morph = morph_to_texture_data(mesh, row_width)
        self.morph_texture = None if morph is None else data_texture(ctx, morph, 4)
        self._vertex_arrays: dict[tuple[int, bool], moderngl.VertexArray] = {}

    def vertex_array(self, program: moderngl.Program, indexed: bool = True) -> moderngl.VertexArray:
        """The vertex array binding this mesh's buffers to ``program``'s attributes."""
        key = (program.glo, indexed)
        vao = self._vertex_arrays.get(key)
        if vao is None:
            content = [
                (buffer, ATTRIBUTE_FORMATS[name], name) for name, buffer in self._buffers.items() if name in program
            ]
            index_buffer = self._indices if indexed else None
            vao = self._ctx.vertex_array(program, content, index_buffer=index_buffer, index_element_size=4)
            self._vertex_arrays[key] = vao
        return vao

    def release(self) -> None:
        for vao in self._vertex_arrays.values():
            vao.release()
        for buffer in self._buffers.values():
            buffer.release()
        self._indices.release()
        if self.morph_texture is not None:
            self.morph_texture.release()
        self._vertex_arrays.clear()
