"""The studio floor: a disc under the model that fades into the background, lit by the key light
and the environment, darkened by a soft shadow of the skinned meshes (shadow map from the key light, PCF).

Pure halves (key light direction in world space, the light's view-projection) first, then the
GL pass that owns the shadow map and the floor program.
"""

from __future__ import annotations

import moderngl
import numpy as np

from skinrender.maths.transform import look_at
from skinrender.renderer import units
from skinrender.renderer.ibl import EnvironmentLight
from skinrender.renderer.punctual import PackedLights, bind_lights
from skinrender.renderer.scene import Ground

# Must match KEY_DIRECTION in shaders/include/lighting.glsl: towards the key light, view space.
KEY_DIRECTION_VIEW = np.array([0.5, 0.6, 0.6]) / np.linalg.norm([0.5, 0.6, 0.6])
MIN_LIGHT_ELEVATION = 0.35  # least y of the world light direction: the shadow stays near the model
SHADOW_MAP_SIZE = 512


def key_light_direction(view: np.ndarray) -> np.ndarray:
    """(3,) float64 unit world direction towards the key light, kept above the floor.

    The key light is fixed in view space (lighting.glsl), so in the world it is the inverse of
    the view rotation applied to KEY_DIRECTION_VIEW. Below MIN_LIGHT_ELEVATION it is raised, so
    a camera looking up from below still casts the shadow onto the floor, not along it.
    """
    rotation = np.asarray(view, dtype=np.float64)[:3, :3]
    direction = rotation.T @ KEY_DIRECTION_VIEW
    horizontal = np.array([direction[0], 0.0, direction[2]])
    if direction[1] < MIN_LIGHT_ELEVATION:
        length = np.linalg.norm(horizontal)
        horizontal = horizontal / length if length > 1e-9 else np.array([1.0, 0.0, 0.0])
        direction = horizontal * np.sqrt(1.0 - MIN_LIGHT_ELEVATION**2) + [0.0, MIN_LIGHT_ELEVATION, 0.0]
    return direction / np.linalg.norm(direction)


def light_view_projection(view: np.ndarray, ground: Ground) -> np.ndarray:
    """(4, 4) float32 world -> shadow-map clip space: an orthographic box around the model's sphere.

    Row-major mathematical layout; x, y in [-1, 1] cover the sphere as seen from the light and
    depth spans the sphere from just in front of it to just behind it.
    """
    forward = -key_light_direction(view)  # the light looks along -direction
    center = np.asarray(ground.center, dtype=np.float64)
    radius = max(float(ground.radius), 1e-6)
    helper = np.array([0.0, 0.0, 1.0]) if abs(forward[1]) > 0.99 else np.array([0.0, 1.0, 0.0])
    look = look_at(center, center + forward, helper)  # the sphere's centre at the light-view origin
    ortho = np.diag([1.0 / radius, 1.0 / radius, -1.0 / (1.05 * radius), 1.0])  # z in [-1.05r, 1.05r]
    return (ortho @ look).astype(np.float32)


def _column_major(matrix: np.ndarray) -> bytes:
    return np.ascontiguousarray(np.asarray(matrix, dtype=np.float32).T).tobytes()


class GroundPass:
    """Owns the shadow map and the floor program of one Renderer.

    ``render_shadow(draw_depth)`` fills the shadow map, calling ``draw_depth(light_matrix)`` to
    draw every mesh depth-only from the light; ``draw_floor`` then draws the floor into the bound
    scene target (blended over the background, writing depth so the model covers it). In mode
    "shadow" the floor itself is invisible: only its shadow is drawn, as black with alpha.
    """

    def __init__(
        self,
        ctx: moderngl.Context,
        programs,
        shade: str,
        mode: str = "floor",
        defines: dict[str, object] | None = None,
        environment: EnvironmentLight | None = None,
    ) -> None:
        """defines : extra shader defines (the film look); environment : the lit view's light"""
        self._ctx = ctx
        self._environment = environment
        self.shadow_map = ctx.depth_texture((SHADOW_MAP_SIZE, SHADOW_MAP_SIZE))
        self.shadow_map.repeat_x = self.shadow_map.repeat_y = False  # outside the map: lit
        self.shadow_map.compare_func = "<="  # sampler2DShadow: 2x2 filtered compare per tap
        self._framebuffer = ctx.framebuffer(depth_attachment=self.shadow_map)
        floor_defines: dict[str, object] = {f"SHADE_{shade.upper()}": None, **(defines or {})}
        if mode == "shadow":
            floor_defines["SHADOW_CATCHER"] = None
        self._floor = programs.get("ground.vert", "ground.frag", floor_defines)
        shadow_map = self._floor.get("u_shadow_map", None)
        if isinstance(shadow_map, moderngl.Uniform):  # absent without the key light: no shadow to read
            shadow_map.value = units.SHADOW_MAP
        self._quad = ctx.vertex_array(self._floor, [])
        self.light_matrix = np.eye(4, dtype=np.float32)

    def render_shadow(self, view: np.ndarray, ground: Ground, draw_depth) -> None:
        ctx = self._ctx
        self.light_matrix = light_view_projection(view, ground)
        self._framebuffer.use()
        ctx.viewport = (0, 0, SHADOW_MAP_SIZE, SHADOW_MAP_SIZE)
        self._framebuffer.clear(depth=1.0)
        ctx.enable_only(moderngl.DEPTH_TEST)  # no culling: thin or open meshes still cast
        draw_depth(self.light_matrix)

    def draw_floor(
        self, view: np.ndarray, projection: np.ndarray, ground: Ground, lights: PackedLights | None = None
    ) -> None:
        """Draw the floor; ``lights``: the file's lights of this frame, for a program that reads them."""
        ctx = self._ctx
        program = self._floor
        program["u_view"].write(_column_major(view))
        program["u_projection"].write(_column_major(projection))
        light_matrix = program.get("u_light_matrix", None)
        if isinstance(light_matrix, moderngl.Uniform):  # absent without the key light
            light_matrix.write(_column_major(self.light_matrix))
        program["u_floor"].value = (
            float(ground.center[0]),
            float(ground.height),
            float(ground.center[2]),
            ground.REACH * float(ground.radius),
        )
        self.shadow_map.use(location=units.SHADOW_MAP)
        if self._environment is not None:
            self._environment.bind(program, view)
        if lights is not None:
            bind_lights(program, lights)
        ctx.enable_only(moderngl.DEPTH_TEST | moderngl.BLEND)
        ctx.blend_func = (moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA)  # premultiplied "over"
        self._quad.render(moderngl.TRIANGLE_STRIP, vertices=4)

    def release(self) -> None:
        self._quad.release()
        self._framebuffer.release()
        self.shadow_map.release()
