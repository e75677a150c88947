"""The file's punctual lights as the lit shaders read them: view-space uniform arrays (lighting.glsl).

Pure half first (world -> view space, spot cone -> the extension's angular scale and offset), then
the one function that writes them into a program.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from skinrender.renderer.scene import DIRECTIONAL, MAX_PUNCTUAL_LIGHTS, SPOT, PunctualLights

DEFINE = "PUNCTUAL_LIGHTS"  # the shader define, its value the arrays' length
MIN_CONE_WIDTH = 0.001  # the extension's guard against inner and outer cones of one angle


@dataclass(frozen=True)
class PackedLights:
    """One frame's lights as uniform bytes: ``count`` and four arrays of MAX_PUNCTUAL_LIGHTS entries
    (lighting.glsl): position (vec4: view-space xyz, w 1 for a position, 0 for a directional
    light), direction (vec4: the view-space way the light travels, w 1 / range or 0), colour (vec3)
    and cone (vec2: the spot's angular scale and offset; 0 and 1 for no cone)."""

    count: int
    position: bytes
    direction: bytes
    color: bytes
    cone: bytes


def pack_lights(lights: PunctualLights | None, view: np.ndarray) -> PackedLights:
    """``lights`` (world space) seen from camera ``view`` (4, 4), as the shader's uniforms.

    The spot's angular attenuation is KHR_lights_punctual's:
    ``clamp(cos_angle * scale + offset, 0, 1) ** 2`` with ``scale = 1 / max(0.001, cos_inner -
    cos_outer)`` and ``offset = -cos_outer * scale``: 1 inside the inner cone, 0 outside the outer.
    """
    count = 0 if lights is None else min(lights.count, MAX_PUNCTUAL_LIGHTS)
    position = np.zeros((MAX_PUNCTUAL_LIGHTS, 4), np.float32)
    direction = np.zeros((MAX_PUNCTUAL_LIGHTS, 4), np.float32)
    color = np.zeros((MAX_PUNCTUAL_LIGHTS, 3), np.float32)
    cone = np.zeros((MAX_PUNCTUAL_LIGHTS, 2), np.float32)
    if lights is not None and count:
        view = np.asarray(view, dtype=np.float64)
        kind = lights.kind[:count]
        position[:count, :3] = lights.position[:count] @ view[:3, :3].T + view[:3, 3]
        position[:count, 3] = kind != DIRECTIONAL
        direction[:count, :3] = lights.direction[:count] @ view[:3, :3].T
        reach = lights.range[:count].astype(np.float64)
        direction[:count, 3] = np.where(reach > 0, 1.0 / np.where(reach > 0, reach, 1.0), 0.0)
        color[:count] = lights.color[:count]
        inner, outer = lights.cone[:count, 0].astype(np.float64), lights.cone[:count, 1].astype(np.float64)
        scale = 1.0 / np.maximum(MIN_CONE_WIDTH, inner - outer)
        spot = kind == SPOT
        cone[:count, 0] = np.where(spot, scale, 0.0)
        cone[:count, 1] = np.where(spot, -outer * scale, 1.0)
    return PackedLights(count, position.tobytes(), direction.tobytes(), color.tobytes(), cone.tobytes())


def bind_lights(program: moderngl.Program, packed: PackedLights) -> None:
    """Write ``packed`` into ``program``'s light uniforms (those the compiler kept)."""
    count = program.get("u_light_count", None)
    if isinstance(count, moderngl.Uniform):
        count.value = packed.count
    for name in ("position", "direction", "color", "cone"):
        member = program.get(f"u_light_{name}", None)
        if isinstance(member, moderngl.Uniform):
            data = getattr(packed, name)
            member.write(data[: len(data) // MAX_PUNCTUAL_LIGHTS * member.array_length])
