"""Renderer: uploads meshes once, then skins on the GPU, shades and reads back frame after frame."""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass

import moderngl
import numpy as np

from skinrender.colour import joint_colours
from skinrender.errors import OptionError
from skinrender.options import SHADE_MODES
from skinrender.renderer import units
from skinrender.renderer.backends import gl_info
from skinrender.renderer.bones import BonesPass
from skinrender.renderer.film import film_defines
from skinrender.renderer.framebuffers import FLIP_Y, Framebuffers
from skinrender.renderer.gpu_mesh import GpuMesh, GrowingDataTexture, image_texture
from skinrender.renderer.ground import GroundPass
from skinrender.renderer.ibl import EnvironmentLight
from skinrender.renderer.packing import (
    check_frame,
    heat_joint,
    mesh_defines,
    mirrored_draws,
    morph_weight_layout,
    palette_to_texture_data,
    premultiplied,
    texel_rows,
    wrap_texels,
)
from skinrender.renderer.punctual import DEFINE as PUNCTUAL_DEFINE
from skinrender.renderer.punctual import PackedLights, bind_lights, pack_lights
from skinrender.renderer.scene import (
    MAX_PUNCTUAL_LIGHTS,
    Draw,
    FrameInputs,
    MeshData,
    RenderSettings,
    TextureData,
    TextureSlot,
)
from skinrender.renderer.shaders import ProgramCache

PALETTE_ROW_WIDTH = 1024  # texels per row of the per-frame textures: 256 matrices (a multiple of 4: skinning.glsl)
DATA_ROW_WIDTH = 4096  # texels per row of per-mesh morph textures
READBACK_RING = 3  # pixel-pack buffers in flight in render_many
VERTEX_STAGE = "skinned.vert"
FRAGMENT_STAGE = "shaded.frag"
SHADOW_STAGE = "shadow.frag"
GROUND_SHADES = ("lit", "unlit")  # the views where a floor belongs; the debug views never get one
MAX_ANISOTROPY = 16  # the default anisotropy on a GPU: the driver's most, up to this
# Mesa's CPU rasterisers, by GL_RENDERER: their anisotropic path costs 1.3 - 2.4x per textured lit
# 720p frame whatever N (llvmpipe: Fox, Soldier, Michelle, DamagedHelmet), so they default to off.
SOFTWARE_RASTERISERS = ("llvmpipe", "softpipe", "swrast")


@dataclass(frozen=True)
class Frame:
    """One rendered image, row 0 at the top.

    rgba : (H, W, 4) uint8 sRGB with straight alpha (output "srgb8"), or float32 linear
        premultiplied (output "linear")
    depth : (H, W) float32 distance along the view axis, framebuffers.BACKGROUND_DEPTH (1e10) where
        nothing was drawn; or None
    """

    rgba: np.ndarray
    depth: np.ndarray | None = None


class Renderer:
    """Offscreen renderer owning every GL resource it creates; use it as a context manager.

    Made by :meth:`skinrender.renderer.RenderDevice.renderer`, on the device's context, drawing as
    ``settings`` say (:class:`~skinrender.renderer.scene.RenderSettings`), with the compiled
    ``programs`` of that context (None: its own, released with it).
    """

    def __init__(self, ctx: moderngl.Context, settings: RenderSettings, programs: ProgramCache | None = None) -> None:
        if settings.shade not in SHADE_MODES:
            raise OptionError(f"expected one of {', '.join(SHADE_MODES)}", option="shade", value=settings.shade)
        limit = int(ctx.info["GL_MAX_TEXTURE_SIZE"])
        width, height = settings.width, settings.height
        if not (0 < width <= limit and 0 < height <= limit):
            raise OptionError(
                f"each side must be 1 to {limit} pixels on this driver", option="size", value=f"{width}x{height}"
            )
        self.settings = settings
        self.size = (int(width), int(height))
        self.shade = settings.shade
        self.clear_color = (0.0, 0.0, 0.0, 0.0) if settings.shade == "mask" else premultiplied(settings.background)
        self._ctx = ctx
        self.info = gl_info(ctx)  # backend and driver strings, for run reports
        self.timings = {"render": 0.0, "readback": 0.0}  # seconds, accumulated by render_many
        # The device's cache when it passes one: then a context compiles each program once, whatever
        # renderers it makes (llvmpipe also JITs a program's code anew for each program object).
        self._own_programs = programs is None
        self._programs = ProgramCache(ctx) if programs is None else programs
        self._bound_programs: set[int] = set()
        self._meshes: list[GpuMesh] = []
        self._uploaded: Sequence[MeshData] | None = None
        self._textures: dict[int, tuple[TextureData, moderngl.Texture]] = {}
        self._palette = GrowingDataTexture(ctx, 4, PALETTE_ROW_WIDTH)
        self._morph_weights = GrowingDataTexture(ctx, 1, PALETTE_ROW_WIDTH)
        self._ring: list[tuple[moderngl.Buffer, moderngl.Buffer | None]] = []
        self._feedback: moderngl.Buffer | None = None
        opaque = self.clear_color[3] >= 1.0
        self._targets = Framebuffers(
            ctx, self._programs, self.size, settings.msaa, settings.output, settings.depth, opaque
        )
        self._ground: GroundPass | None = None
        self._bones: BonesPass | None = None
        self._joint_colors: moderngl.Texture | None = None
        self._environment: EnvironmentLight | None = None
        # Film look and environment for the lit view only: the other views show data, not light.
        lit = settings.shade == "lit"
        self._film_defines = film_defines(settings.film.tonemap_for(settings.output)) if lit else {}
        # Which lights shine (lit view only): defines only where they differ from the studio's.
        lighting = settings.lighting
        self._light_defines: dict[str, object] = {}
        if lit and not lighting.key:
            self._light_defines["NO_KEY_LIGHT"] = None
        if lit and lighting.punctual:
            self._light_defines[PUNCTUAL_DEFINE] = MAX_PUNCTUAL_LIGHTS
        self._key_shadow = not lit or lighting.key  # the floor's shadow is the key light's
        self.anisotropy = min(float(settings.anisotropy or default_anisotropy(ctx)), max(1.0, ctx.max_anisotropy))
        try:
            if lit:
                self._environment = EnvironmentLight(ctx, settings.lighting, settings.film)
            if settings.ground is not None and settings.shade in GROUND_SHADES:
                self._ground = GroundPass(
                    ctx,
                    self._programs,
                    settings.shade,
                    settings.ground,
                    {**self._film_defines, **self._light_defines},
                    self._environment,
                )
            if settings.bones:
                self._bones = BonesPass(ctx, self._programs, self.size)
            for _ in range(READBACK_RING):
                color = ctx.buffer(reserve=self._targets.color_bytes)
                depth = ctx.buffer(reserve=self._targets.depth_bytes) if settings.depth else None
                self._ring.append((color, depth))
        except Exception:
            self.release()
            raise

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc_info) -> None:
        self.release()

    def release(self) -> None:
        """Free every GL object this renderer created (safe to call twice)."""
        # Unbind our framebuffers first: moderngl re-binds the last used one when it creates the
        # next framebuffer, which is an error once that one is deleted.
        self._ctx.detect_framebuffer(0).use()
        self._release_meshes()
        for color, depth in self._ring:
            color.release()
            if depth is not None:
                depth.release()
        if self._feedback is not None:
            self._feedback.release()
        self._palette.release()
        self._morph_weights.release()
        self._targets.release()
        for owned in (self._ground, self._bones, self._joint_colors, self._environment):
            if owned is not None:
                owned.release()
        if self._own_programs:
            self._programs.release()
        self._ring, self._feedback, self._ground, self._bones, self._joint_colors = [], None, None, None, None
        self._environment = None

    # -- upload -----------------------------------------------------------------------------------

    def upload(self, meshes: Sequence[MeshData]) -> None:
        """Upload the meshes that ``Draw.mesh`` indexes, replacing those uploaded before.

        The same sequence again is a no-op: a batch worker's renderer keeps a model's meshes across
        the jobs of that model.
        """
        if meshes is self._uploaded:
            return
        self._release_meshes()
        for mesh in meshes:
            gpu_mesh = GpuMesh(self._ctx, mesh, min(DATA_ROW_WIDTH, int(self._ctx.info["GL_MAX_TEXTURE_SIZE"])))
            self._meshes.append(gpu_mesh)
            for slot in mesh.material.textures().values():
                texture = slot.texture
                if id(texture) not in self._textures:
                    self._textures[id(texture)] = (texture, image_texture(self._ctx, texture, self.anisotropy))
            # Compile now, so shader errors surface at upload rather than mid-render.
            self._program(self._defines(mesh))
        self._upload_joint_colors(max((m.matrices_needed for m in self._meshes), default=1))
        self._uploaded = meshes

    def _upload_joint_colors(self, count: int) -> None:
        """The joint palette (colour.joint_colours) for joint indices 0..count-1, on its unit."""
        if self._joint_colors is not None:
            self._joint_colors.release()
        width = min(PALETTE_ROW_WIDTH, int(self._ctx.info["GL_MAX_TEXTURE_SIZE"]))
        texels = np.zeros((count, 4), dtype=np.float32)
        texels[:, :3] = joint_colours(count)
        data = wrap_texels(texels, width)
        self._joint_colors = self._ctx.texture((data.shape[1], data.shape[0]), 4, data.tobytes(), dtype="f4")
        self._joint_colors.filter = (moderngl.NEAREST, moderngl.NEAREST)

    def _release_meshes(self) -> None:
        for mesh in self._meshes:
            mesh.release()
        for _, texture in self._textures.values():
            texture.release()
        self._meshes, self._textures, self._uploaded = [], {}, None

    def _defines(self, mesh: MeshData) -> dict[str, object]:
        defines = {**mesh_defines(mesh, self.shade), **self._film_defines, **self._light_defines}
        if self.settings.heat_joints is not None:
            defines["HEAT_JOINT"] = None
        return defines

    def _program(self, defines: dict[str, object]) -> moderngl.Program:
        program = self._programs.get(VERTEX_STAGE, FRAGMENT_STAGE, defines)
        self._bind_sampler_units(program)
        return program

    def _bind_sampler_units(self, program: moderngl.Program) -> None:
        """Point a program's samplers at their fixed texture units, once per program."""
        if program.glo in self._bound_programs:
            return
        self._bound_programs.add(program.glo)
        data = (
            ("u_matrices", units.MATRICES),
            ("u_morph_weights", units.MORPH_WEIGHTS),
            ("u_morph_deltas", units.MORPH_DELTAS),
            ("u_joint_colors", units.JOINT_COLORS),
        )
        for name, unit in data:
            _set(program, name, unit)
        for name, unit in units.SLOTS.items():
            _set(program, f"u_{name}_texture", unit)

    # -- per frame ----------------------------------------------------------------------------------

    def _upload_frame(self, frame: FrameInputs, draws: Sequence[Draw]) -> list[int]:
        """Write this frame's matrices and morph weights into their textures; weight offsets per draw."""
        check_frame(frame, draws, [m.matrices_needed for m in self._meshes], [m.target_count for m in self._meshes])
        palette = self._palette.write(palette_to_texture_data(frame.matrices, PALETTE_ROW_WIDTH))
        weights, offsets = morph_weight_layout(draws, [m.target_count for m in self._meshes])
        width, height = texel_rows(len(weights), PALETTE_ROW_WIDTH)
        padded = np.zeros(width * height, dtype=np.float32)
        padded[: len(weights)] = weights
        morph_weights = self._morph_weights.write(padded.reshape(height, width, 1))
        palette.use(location=units.MATRICES)
        morph_weights.use(location=units.MORPH_WEIGHTS)
        if self._joint_colors is not None:
            self._joint_colors.use(location=units.JOINT_COLORS)
        return offsets

    def _set_draw_uniforms(self, program: moderngl.Program, mesh: GpuMesh, draw: Draw, weight_offset: int) -> None:
        _set(program, "u_matrix_offset", draw.matrix_offset)
        if self.settings.heat_joints is not None:
            _set(
                program, "u_heat_joint", heat_joint(self.settings.heat_joints, draw.matrix_offset, mesh.matrices_needed)
            )
        if mesh.morph_texture is not None:
            mesh.morph_texture.use(location=units.MORPH_DELTAS)
            _set(program, "u_morph_weight_offset", weight_offset)
            _set(program, "u_morph_target_count", mesh.target_count if draw.morph_weights is not None else 0)
            _set(program, "u_vertex_count", mesh.vertex_count)

    def _render(self, frame: FrameInputs) -> None:
        ctx = self._ctx
        offsets = self._upload_frame(frame, frame.draws)
        flipped = FLIP_Y @ np.asarray(frame.projection, dtype=np.float32)
        view = np.ascontiguousarray(np.asarray(frame.view, dtype=np.float32).T).tobytes()
        projection = np.ascontiguousarray(flipped.T).tobytes()
        ground = self._ground
        lights: PackedLights | None = None
        if PUNCTUAL_DEFINE in self._light_defines:
            lights = pack_lights(frame.lights, frame.view)
        ctx.depth_func = "<"
        if ground is not None and frame.ground is not None and self._key_shadow:
            ground.render_shadow(frame.view, frame.ground, lambda light: self._draw_depth(frame, offsets, light))
        scene = self._targets.scene
        if self._environment is not None:
            self._environment.use()
        self._targets.begin_scene(self.clear_color)
        if ground is not None and frame.ground is not None:
            ground.draw_floor(frame.view, flipped, frame.ground, lights)
        ctx.enable_only(moderngl.DEPTH_TEST)
        ctx.cull_face = "back"
        mirrored = mirrored_draws(frame.matrices, frame.draws, [m.mesh.joints is None for m in self._meshes])
        # Opaque and masked first; blended after them (premultiplied "over"), without depth writes.
        blend_last = [self._meshes[d.mesh].mesh.material.alpha_mode == "BLEND" for d in frame.draws]
        order = sorted(range(len(frame.draws)), key=blend_last.__getitem__)
        for i in order:
            draw = frame.draws[i]
            mesh = self._meshes[draw.mesh]
            material = mesh.mesh.material
            blended = material.alpha_mode == "BLEND"
            defines = self._defines(mesh.mesh)
            program = self._program(defines)
            _set_matrix(program, "u_view", view)
            _set_matrix(program, "u_projection", projection)
            self._set_draw_uniforms(program, mesh, draw, offsets[i])
            self._set_material(program, mesh.mesh)
            if self._environment is not None:
                roughness = float(material.roughness) if "CONSTANT_ROUGHNESS" in defines else None
                self._environment.bind(program, frame.view, roughness)
            if lights is not None:
                bind_lights(program, lights)
            # Drawn upside down (see targets.py): the flipped projection turns the winding, hence
            # "cw" for front faces, and a mirroring model matrix turns it back (front and back
            # faces, so culling and two-sided lighting, follow).
            ctx.front_face = "ccw" if mirrored[i] else "cw"
            if material.double_sided:
                ctx.disable(moderngl.CULL_FACE)
            else:
                ctx.enable(moderngl.CULL_FACE)
            if blended:
                ctx.enable(moderngl.BLEND)
                ctx.blend_func = (moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA)
                scene.depth_mask = False
            else:
                ctx.disable(moderngl.BLEND)
                scene.depth_mask = True
            mesh.vertex_array(program).render(moderngl.TRIANGLES, vertices=mesh.index_count)
        scene.depth_mask = True
        if self._bones is not None and frame.bones is not None:
            self._bones.draw(flipped @ np.asarray(frame.view, dtype=np.float32), frame.bones, scene)
        self._targets.finish(flipped)
        _restore_default_state(ctx)

    def _draw_depth(self, frame: FrameInputs, offsets: list[int], light_matrix: np.ndarray) -> None:
        """Every draw, depth only, seen through ``light_matrix`` (world -> clip): the shadow casters."""
        light = np.ascontiguousarray(light_matrix.T).tobytes()
        identity = np.eye(4, dtype=np.float32).tobytes()
        for draw, offset in zip(frame.draws, offsets):
            mesh = self._meshes[draw.mesh]
            if mesh.mesh.material.alpha_mode == "BLEND":
                continue  # glass and hair cards cast no solid shadow
            program = self._programs.get(VERTEX_STAGE, SHADOW_STAGE, mesh_defines(mesh.mesh, self.shade))
            self._bind_sampler_units(program)
            _set_matrix(program, "u_view", identity)
            _set_matrix(program, "u_projection", light)
            self._set_draw_uniforms(program, mesh, draw, offset)
            mesh.vertex_array(program).render(moderngl.TRIANGLES, vertices=mesh.index_count)

    def _set_material(self, program: moderngl.Program, mesh: MeshData) -> None:
        material = mesh.material
        _set(program, "u_base_color", tuple(float(c) for c in material.base_color))
        _set(program, "u_metallic", float(material.metallic))
        _set(program, "u_roughness", float(material.roughness))
        _set(program, "u_emissive", tuple(float(c) for c in material.emissive))
        _set(program, "u_alpha_cutoff", float(material.alpha_cutoff))
        _set(program, "u_normal_scale", float(material.normal_scale))
        _set(program, "u_occlusion_strength", float(material.occlusion_strength))
        _set(program, "u_dielectric_f0", tuple(float(c) for c in material.dielectric_f0))
        _set(program, "u_specular_weight", float(material.specular_weight))
        for name, slot in material.textures().items():
            self._textures[id(slot.texture)][1].use(location=units.SLOTS[name])
            _set_matrix(program, f"u_{name}_uv", _uv_matrix(slot))

    def _collect(self, slot: tuple[moderngl.Buffer, moderngl.Buffer | None]) -> Frame:
        width, height = self.size
        color, depth = slot
        rgba = np.empty((height, width, 4), dtype=np.uint8 if self._targets.output == "srgb8" else np.float32)
        color.read_into(rgba)
        distance = None
        if depth is not None:
            distance = np.empty((height, width), dtype=np.float32)
            depth.read_into(distance)
        return Frame(rgba, distance)

    def draw(self, frame: FrameInputs) -> Frame:
        """Render one frame and read it back (synchronous)."""
        return next(self.render_many([frame]))

    def render_many(self, frames: Iterable[FrameInputs]) -> Iterator[Frame]:
        """Render frames in order, reading frame k back while frame k+1 is being rendered.

        The readback of each frame goes to its own pixel-pack buffer of a small ring, so the
        only stall is the copy out of the buffer one frame later.
        """
        pending: deque[tuple[moderngl.Buffer, moderngl.Buffer | None]] = deque()
        for index, frame in enumerate(frames):
            t0 = time.perf_counter()
            self._render(frame)
            slot = self._ring[index % len(self._ring)]
            self._targets.read_into(*slot)
            pending.append(slot)
            self.timings["render"] += time.perf_counter() - t0
            if len(pending) > 1:
                yield self._timed_collect(pending.popleft())
        while pending:
            yield self._timed_collect(pending.popleft())

    def _timed_collect(self, slot: tuple[moderngl.Buffer, moderngl.Buffer | None]) -> Frame:
        t0 = time.perf_counter()
        frame = self._collect(slot)
        self.timings["readback"] += time.perf_counter() - t0
        return frame

    def skin_positions(self, mesh: int, frame: FrameInputs, draw: Draw) -> np.ndarray:
        """World positions of uploaded mesh ``mesh`` as the vertex stage computes them.

        Runs the same vertex shader (same skinning include, same defines) as rendering, with
        transform feedback of ``v_world_position``, in the mesh's own vertex order.

        Returns
        -------
        (V, 3) float32
        """
        return self._transform_feedback(mesh, frame, draw, "v_world_position")

    def _transform_feedback(self, mesh: int, frame: FrameInputs, draw: Draw, varying: str) -> np.ndarray:
        """(V, 3) float32 values of vec3 output ``varying`` of the vertex stage, per vertex."""
        if not 0 <= mesh < len(self._meshes):
            raise ValueError(f"mesh {mesh} not uploaded ({len(self._meshes)} meshes)")
        draw = Draw(mesh, draw.matrix_offset, draw.morph_weights)
        gpu_mesh = self._meshes[mesh]
        offsets = self._upload_frame(frame, (draw,))
        program = self._programs.get(VERTEX_STAGE, None, mesh_defines(gpu_mesh.mesh, self.shade), varyings=(varying,))
        self._bind_sampler_units(program)
        self._set_draw_uniforms(program, gpu_mesh, draw, offsets[0])
        size = gpu_mesh.vertex_count * 12
        if self._feedback is None or self._feedback.size < size:
            if self._feedback is not None:
                self._feedback.release()
            self._feedback = self._ctx.buffer(reserve=size)
        self._targets.scene.use()  # a draw needs a complete framebuffer, even with rasterisation off
        gpu_mesh.vertex_array(program, indexed=False).transform(
            self._feedback, mode=moderngl.POINTS, vertices=gpu_mesh.vertex_count
        )
        positions = np.empty((gpu_mesh.vertex_count, 3), dtype=np.float32)
        self._feedback.read_into(positions, size=size)
        return positions


def default_anisotropy(ctx: moderngl.Context) -> int:
    """The anisotropy of a render without RenderSettings.anisotropy: MAX_ANISOTROPY (the driver's
    most, up to it) on a GPU, 1 (off) on a software rasteriser."""
    renderer = str(ctx.info.get("GL_RENDERER", "")).lower()
    return 1 if any(name in renderer for name in SOFTWARE_RASTERISERS) else MAX_ANISOTROPY


def _set(program: moderngl.Program, name: str, value) -> None:
    """Set a uniform if the compiler kept it (unused uniforms are optimised away)."""
    member = program.get(name, None)
    if isinstance(member, moderngl.Uniform):
        member.value = value


def _set_matrix(program: moderngl.Program, name: str, column_major: bytes) -> None:
    member = program.get(name, None)
    if isinstance(member, moderngl.Uniform):
        member.write(column_major)


def _uv_matrix(slot: TextureSlot) -> bytes:
    """The slot's 2x3 texture-coordinate transform as a GLSL mat3 (column-major bytes)."""
    a, b, c, d, e, f = slot.transform
    return np.array([[a, d, 0.0], [b, e, 0.0], [c, f, 1.0]], dtype=np.float32).tobytes()


def _restore_default_state(ctx: moderngl.Context) -> None:
    """Leave the context as GL defaults have it: no tests, no blending, default blend function."""
    ctx.enable_only(moderngl.NOTHING)
    ctx.front_face = "ccw"
    ctx.blend_func = (moderngl.ONE, moderngl.ZERO)
    ctx.depth_func = "<"
