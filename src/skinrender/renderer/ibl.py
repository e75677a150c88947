"""The GL half of image-based lighting: the prefiltered environment, its irradiance cube and the
BRDF table as textures, and the uniforms of ibl.glsl, irradiance.glsl and tonemap.glsl (prefilter.py
is the pure half). The irradiance cube is bound once per frame and read with one seamless lookup
per vertex (or per fragment under a normal map, and on the floor).

Draws whose roughness is one constant (no metallic-roughness texture: most characters) take a
cheaper path with the same light: a cube map of the mip chain's lookup at that roughness (the two
levels beside it blended, as the chain's trilinear filter does), read once bilinearly, and the
BRDF table's row for it as uniforms. Others read the equirect mip chain
(trilinear, at the roughness of each fragment) and the whole table. On llvmpipe this halves the
cost of the environment's specular light in a lit frame.
"""

from __future__ import annotations

import moderngl
import numpy as np

from skinrender.renderer import units
from skinrender.renderer.environment import cube_directions
from skinrender.renderer.film import FilmLook
from skinrender.renderer.gpu_mesh import write_levels
from skinrender.renderer.lighting import Lighting
from skinrender.renderer.prefilter import (
    brdf_lut,
    brdf_row,
    chain_level,
    environment_key,
    prefiltered_environment,
    specular_at,
)


def environment_from_view(view: np.ndarray, rotation_degrees: float) -> np.ndarray:
    """(3, 3) float32: view-space direction -> direction in the environment map's own frame.

    World = transpose(view rotation) @ view-space; a feature of the map at direction d is shown at
    R_y(rotation) d, so a world direction looks the map up at R_y(rotation)^T @ world.
    """
    angle = np.radians(rotation_degrees)
    cos, sin = np.cos(angle), np.sin(angle)
    turn = np.array([[cos, 0.0, sin], [0.0, 1.0, 0.0], [-sin, 0.0, cos]])  # R_y(angle)
    rotation = np.asarray(view, dtype=np.float64)[:3, :3]
    return (turn.T @ rotation.T).astype(np.float32)


GL_TEXTURE_CUBE_MAP_SEAMLESS, GL_RGBA32F = 0x884F, 0x8814
# A draw of one constant roughness reads a cube level made for it; roughness is rounded to the 8
# bits a texture would give it, so a renderer keeps at most this many (1.5 MB each at most).
ROUGHNESS_STEPS = 255


def _rgba32f(image: np.ndarray) -> np.ndarray:
    # 32-bit floats, not 16: llvmpipe filters them faster (no half-float unpacking), at 1.4 MB more.
    rgba = np.ones((*image.shape[:-1], 4), dtype=np.float32)
    rgba[..., :3] = image
    return rgba


class EnvironmentLight:
    """Owns the environment's GL textures for one Renderer; ``bind`` sets a program up per frame."""

    def __init__(self, ctx: moderngl.Context, lighting: Lighting, film: FilmLook) -> None:
        self.lighting = lighting
        self.film = film
        self._ctx = ctx
        prefiltered = prefiltered_environment(environment_key(lighting.environment))
        levels = self._levels = prefiltered.specular
        self.max_lod = float(len(levels) - 1)
        irradiance = prefiltered.irradiance
        self.irradiance = ctx.texture_cube(irradiance.shape[2:0:-1], 4, _rgba32f(irradiance).tobytes(), dtype="f4")
        self._cubes: dict[int, moderngl.TextureCube] = {}
        self._chain: moderngl.Texture | None = None  # made on first use: most characters only need cubes
        lut = self._lut = brdf_lut()
        self.lut = ctx.texture(lut.shape[1::-1], 2, np.ascontiguousarray(lut, dtype=np.float32).tobytes(), dtype="f4")
        ctx.enable_direct(GL_TEXTURE_CUBE_MAP_SEAMLESS)  # bilinear filtering reads across cube faces
        self.lut.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self.lut.repeat_x = self.lut.repeat_y = False

    @property
    def texture(self) -> moderngl.Texture:
        """The equirect mip chain, made on first use (most characters never read it); its levels
        are the prefiltered ones, written as they are allocated (:func:`write_levels`)."""
        if self._chain is None:
            levels = self._levels
            height, width = levels[0].shape[:2]
            texture = self._ctx.texture((width, height), 4, _rgba32f(levels[0]).tobytes(), dtype="f4")
            try:
                write_levels(self._ctx, texture, [_rgba32f(image) for image in levels[1:]], GL_RGBA32F)
            except Exception:
                texture.release()
                raise
            texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
            texture.repeat_x, texture.repeat_y = True, False  # u wraps around, v stops at the poles
            self._chain = texture
        return self._chain

    def _cube(self, roughness: float) -> moderngl.TextureCube:
        """The cube map of the prefiltered light for one roughness, made on first use: the face size
        of the sharper mip level it blends (a quarter of its width), so it is as sharp as the chain."""
        step = round(min(max(roughness, 0.0), 1.0) * ROUGHNESS_STEPS)
        cube = self._cubes.get(step)
        if cube is None:
            rounded = step / ROUGHNESS_STEPS
            face = self._levels[chain_level(self._levels, rounded)[0]].shape[1] // 4
            radiance = specular_at(self._levels, rounded, cube_directions(face))
            cube = self._cubes[step] = self._ctx.texture_cube((face, face), 4, _rgba32f(radiance).tobytes(), dtype="f4")
        return cube

    def use(self) -> None:
        """Bind the BRDF table and the irradiance cube to their units (once per frame)."""
        self.lut.use(location=units.BRDF_LUT)
        self.irradiance.use(location=units.IRRADIANCE)

    def bind(self, program: moderngl.Program, view: np.ndarray, roughness: float | None = None) -> None:
        """Set the environment and film-look uniforms of ``program`` for camera ``view`` and bind its
        specular light: for ``roughness`` (programs with CONSTANT_ROUGHNESS) the cube made for it
        and the BRDF table's row, else the mip chain and the whole table."""
        (self.texture if roughness is None else self._cube(roughness)).use(location=units.ENVIRONMENT)
        values = {
            "u_environment": units.ENVIRONMENT,
            "u_brdf_lut": units.BRDF_LUT,
            "u_irradiance": units.IRRADIANCE,
            "u_environment_intensity": self.lighting.environment_scale,  # 0 when --lights leaves it out
            "u_environment_max_lod": self.max_lod,
            "u_exposure_scale": self.film.scale,
        }
        for name, value in values.items():
            member = program.get(name, None)
            if isinstance(member, moderngl.Uniform):  # absent where the compiler dropped it
                member.value = value
        row = program.get("u_brdf_row", None)
        if isinstance(row, moderngl.Uniform) and roughness is not None:
            row.write(brdf_row(self._lut, roughness).tobytes())
        matrix = program.get("u_environment_from_view", None)
        if isinstance(matrix, moderngl.Uniform):
            matrix.write(environment_from_view(view, self.lighting.rotation).T.tobytes())

    def release(self) -> None:
        if self._chain is not None:
            self._chain.release()
            self._chain = None
        self.lut.release()
        self.irradiance.release()
        for cube in self._cubes.values():
            cube.release()
        self._cubes.clear()
