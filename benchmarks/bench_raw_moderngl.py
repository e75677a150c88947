"""The raw moderngl floor under the renderer (issue "Headless GPU renderer": speed).

    python benchmarks/bench_raw_moderngl.py [--frames 120] [--repeats 3] [--srgb] [--resolve blit|shader]
                                            [--studio] [--depth-texture] [--pbo] [--smoke]

The minimal path the issue measures: the same ~30k-triangle, 4-influence tube as
bench_renderer.py, joint matrices in an RGBA32F texture read with texelFetch in the vertex
shader, one N.L term in the fragment shader, an MSAA renderbuffer FBO (RGBA8 + depth24)
resolved with ctx.copy_framebuffer into a single-sample FBO, fbo.read() bytes every frame.
Each flag adds one feature of the renderer, to find which ones cost:

  --srgb           SRGB8_ALPHA8 targets (textures) written with GL_FRAMEBUFFER_SRGB on
  --resolve shader resolve (and flip rows) in a full-screen pass reading the samples
  --studio         the renderer's lighting (include/lighting.glsl: the GGX key light and the
                   image-based light of the built-in studio, on the constant-roughness path)
                   instead of one N.L; its irradiance per fragment (the renderer's is per vertex)
  --depth-texture  depth as a (multisample) texture rather than a renderbuffer
  --pbo            read into a ring of pixel-pack buffers, collected one frame later

Prints best frames/s and least process CPU ms per frame (all threads) over ``--repeats`` runs.
``--smoke`` (checks that it runs): 64x64, 4 frames, one run, of the bare path and of every feature at once.
"""

from __future__ import annotations

import argparse
import re
import time
from collections import deque

import moderngl
import numpy as np

from bench_renderer import CASES, SMOKE_CASES, bend_palettes, camera, tube_mesh
from skinrender.renderer import create_context
from skinrender.renderer.film import FilmLook
from skinrender.renderer.ibl import EnvironmentLight
from skinrender.renderer.lighting import Lighting
from skinrender.renderer.prefilter import LUT_SIZE
from skinrender.renderer.shaders import read_shader_file

GL_FRAMEBUFFER_SRGB = 0x8DB9
GL_SRGB8_ALPHA8 = 0x8C43

VERTEX = """
#version 330 core
uniform sampler2D u_matrices;
uniform mat4 u_view_projection;
uniform mat4 u_view;
in vec3 a_position;
in vec3 a_normal;
in uvec4 a_joints0;
in vec4 a_weights0;
out vec3 v_normal;
out vec3 v_view_position;
mat4 joint(uint j) {
    int t = int(j) * 4;
    return mat4(texelFetch(u_matrices, ivec2(t, 0), 0), texelFetch(u_matrices, ivec2(t + 1, 0), 0),
                texelFetch(u_matrices, ivec2(t + 2, 0), 0), texelFetch(u_matrices, ivec2(t + 3, 0), 0));
}
void main() {
    mat4 skin = a_weights0.x * joint(a_joints0.x) + a_weights0.y * joint(a_joints0.y)
              + a_weights0.z * joint(a_joints0.z) + a_weights0.w * joint(a_joints0.w);
    vec4 world = skin * vec4(a_position, 1.0);
    v_normal = mat3(u_view) * (mat3(skin) * a_normal);
    v_view_position = (u_view * world).xyz;
    gl_Position = u_view_projection * world;
}
"""

SIMPLE_FRAGMENT = """
#version 330 core
in vec3 v_normal;
in vec3 v_view_position;
out vec4 f_color;
void main() {
    float n_dot_l = max(dot(normalize(v_normal), vec3(0.48, 0.58, 0.65)), 0.0);
    f_color = vec4(vec3(0.8, 0.55, 0.4) * (0.2 + n_dot_l), 1.0);
}
"""

ROUGHNESS = 0.5  # bench_renderer.py's tube material: metallic 0, roughness 0.5
STUDIO_FRAGMENT = """
#version 330 core
#define CONSTANT_ROUGHNESS
#define BRDF_COLUMNS {columns}
in vec3 v_normal;
in vec3 v_view_position;
out vec4 f_color;
{lighting}
void main() {{
    vec3 n = normalize(v_normal);
    vec3 rgb = studio_lighting(n, normalize(-v_view_position), vec3(0.8, 0.55, 0.4), 0.0, {roughness}, vec3(0.04),
                               1.0, 1.0, environment_irradiance(n));
    f_color = vec4(rgb, 1.0);
}}
"""
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$', re.MULTILINE)


def inlined(name: str, seen: set[str]) -> str:
    """Shader chunk ``name`` with its includes pasted in, each chunk once (moderngl's includes do not nest)."""
    seen.add(name)
    return INCLUDE.sub(lambda m: "" if m[1] in seen else inlined(m[1], seen), read_shader_file(name))


RESOLVE_VERTEX = """
#version 330 core
void main() {
    vec2 corner = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    gl_Position = vec4(corner * 2.0 - 1.0, 0.0, 1.0);
}
"""

RESOLVE_FRAGMENT = """
#version 330 core
uniform sampler2DMS u_color;
out vec4 f_color;
void main() {
    ivec2 size = textureSize(u_color);
    ivec2 p = ivec2(gl_FragCoord.x, size.y - 1 - int(gl_FragCoord.y));
    vec4 sum = texelFetch(u_color, p, 0) + texelFetch(u_color, p, 1) + texelFetch(u_color, p, 2)
             + texelFetch(u_color, p, 3);
    f_color = sum * 0.25;
}
"""


class RawPath:
    """Every GL object of one configuration of the raw path."""

    def __init__(self, ctx: moderngl.Context, mesh, size: tuple[int, int, int], args) -> None:
        width, height, msaa = size
        self.ctx, self.size, self.msaa, self.args = ctx, (width, height), msaa, args
        fragment = SIMPLE_FRAGMENT
        self.light = None
        if args.studio:
            lighting = inlined("include/lighting.glsl", set())
            fragment = STUDIO_FRAGMENT.format(columns=LUT_SIZE, lighting=lighting, roughness=ROUGHNESS)
            self.light = EnvironmentLight(ctx, Lighting(), FilmLook())
        self.program = ctx.program(vertex_shader=VERTEX, fragment_shader=fragment)
        self.program["u_matrices"].value = 0
        buffers = [
            (ctx.buffer(np.ascontiguousarray(mesh.positions).tobytes()), "3f", "a_position"),
            (ctx.buffer(np.ascontiguousarray(mesh.normals).tobytes()), "3f", "a_normal"),
            (ctx.buffer(np.ascontiguousarray(mesh.joints, dtype=np.uint16).tobytes()), "4u2", "a_joints0"),
            (ctx.buffer(np.ascontiguousarray(mesh.weights).tobytes()), "4f", "a_weights0"),
        ]
        self.vao = ctx.vertex_array(
            self.program, buffers, index_buffer=ctx.buffer(mesh.indices.tobytes()), index_element_size=4
        )
        self.index_count = len(mesh.indices)
        self.matrices = ctx.texture((int(mesh.joints.max() + 1) * 4, 1), 4, dtype="f4")
        self.matrices.filter = (moderngl.NEAREST, moderngl.NEAREST)
        colour_format = {"internal_format": GL_SRGB8_ALPHA8} if args.srgb else {}
        shader_resolve = msaa and args.resolve == "shader"
        # moderngl renderbuffers take no internal format: sRGB targets are textures.
        attachment = ctx.texture if shader_resolve or args.srgb else ctx.renderbuffer
        self.scene_color = attachment(self.size, 4, samples=msaa, **colour_format)
        if args.depth_texture:
            depth = ctx.depth_texture(self.size, samples=msaa)
        else:
            depth = ctx.depth_renderbuffer(self.size, samples=msaa)
        self.scene = ctx.framebuffer([self.scene_color], depth)
        output = (ctx.texture if args.srgb else ctx.renderbuffer)(self.size, 4, **colour_format)
        self.output = ctx.framebuffer([output]) if msaa else self.scene
        self.resolve = None
        if shader_resolve:
            resolve = ctx.program(vertex_shader=RESOLVE_VERTEX, fragment_shader=RESOLVE_FRAGMENT)
            self.resolve = ctx.vertex_array(resolve, [])
        self.ring = [ctx.buffer(reserve=width * height * 4) for _ in range(3)] if args.pbo else []

    def render(self, palette: np.ndarray, view: np.ndarray, projection: np.ndarray) -> None:
        ctx = self.ctx
        self.matrices.write(np.ascontiguousarray(palette.transpose(0, 2, 1)).tobytes())
        self.matrices.use(0)
        self.program["u_view_projection"].write((projection @ view).T.copy().tobytes())
        if "u_view" in self.program:
            self.program["u_view"].write(view.T.copy().tobytes())
        if self.light is not None:
            self.light.bind(self.program, view, ROUGHNESS)
        self.scene.use()
        if self.args.srgb:
            ctx.enable_direct(GL_FRAMEBUFFER_SRGB)
        self.scene.clear(0.05, 0.05, 0.05, 1.0, depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        self.vao.render(moderngl.TRIANGLES, vertices=self.index_count)
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        if self.resolve is not None:
            self.output.use()
            self.scene_color.use(0)
            self.resolve.render(moderngl.TRIANGLES, vertices=3)
        elif self.msaa:
            ctx.copy_framebuffer(self.output, self.scene)
        ctx.disable_direct(GL_FRAMEBUFFER_SRGB)

    def run(self, palettes: np.ndarray, view: np.ndarray, projection: np.ndarray) -> None:
        """Render and read back every palette; with --pbo frame k is collected after frame k+1 is queued."""
        width, height = self.size
        pending: deque[moderngl.Buffer] = deque()
        for index, palette in enumerate(palettes):
            self.render(palette, view, projection)
            if not self.ring:
                self.output.read(components=4)
                continue
            slot = self.ring[index % len(self.ring)]
            self.output.read_into(slot, components=4)
            pending.append(slot)
            if len(pending) > 1:
                pending.popleft().read_into(np.empty((height, width, 4), np.uint8))
        for slot in pending:
            slot.read_into(np.empty((height, width, 4), np.uint8))


def measure(path: RawPath, palettes: np.ndarray, repeats: int) -> tuple[float, float]:
    """Best frames/s and least process CPU ms per frame over the repeats, after a warm-up."""
    width, height = path.size
    view, projection = camera(width / height)
    path.run(palettes[:10], view, projection)
    best, least_cpu = 0.0, float("inf")
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        path.run(palettes, view, projection)
        best = max(best, len(palettes) / (time.perf_counter() - start))
        least_cpu = min(least_cpu, (time.process_time() - start_cpu) / len(palettes) * 1000)
    return best, least_cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--srgb", action="store_true")
    parser.add_argument("--resolve", choices=("blit", "shader"), default="blit")
    parser.add_argument("--studio", action="store_true")
    parser.add_argument("--depth-texture", action="store_true")
    parser.add_argument("--pbo", action="store_true")
    parser.add_argument("--smoke", action="store_true", help="64x64, 4 frames, one run: checks that the benchmark runs")
    args = parser.parse_args()
    configurations = [args]
    if args.smoke:
        args.frames, args.repeats = 4, 1
        every = {"srgb": True, "resolve": "shader", "studio": True, "depth_texture": True, "pbo": True}
        configurations.append(argparse.Namespace(**{**vars(args), **every}))
    ctx = create_context("auto")
    mesh = tube_mesh()
    palettes = bend_palettes(args.frames)
    for config in configurations:
        features = [name for name in ("srgb", "studio", "depth_texture", "pbo") if getattr(config, name)]
        print(
            f"{ctx.info['GL_RENDERER']}; raw moderngl, {len(mesh.indices) // 3} triangles; "
            f"resolve {config.resolve}; {' '.join(features) or 'no extra features'}"
        )
        for size in SMOKE_CASES if args.smoke else CASES:
            fps, cpu = measure(RawPath(ctx, mesh, size, config), palettes, args.repeats)
            print(f"{size[0]}x{size[1]} msaa {size[2]}  raw    {fps:6.1f} frames/s  {cpu:5.1f} ms CPU/frame")
    ctx.release()


if __name__ == "__main__":
    main()
