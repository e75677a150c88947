"""Renderer throughput on a synthetic skinned mesh (issue "Headless GPU renderer": speed).

    python benchmarks/bench_renderer.py [--frames 120] [--repeats 3] [--ground] [--smoke]

A ~30k-triangle tube skinned to a ~60-joint chain, bent differently every frame, rendered with
Renderer.render_many (render + readback, output "srgb8") at 1280x720 MSAA 4 and 512x512 without
MSAA, lit and unlit. The CPU is shared, so each case runs ``--repeats`` times after a warm-up and
the best frames/s is printed. ``--smoke``: 64x64 with and without MSAA, 4 frames, one run, with
the ground (checks that it runs).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from skinrender.renderer import Renderer, create_context
from skinrender.renderer.scene import Draw, FrameInputs, Ground, MaterialData, MeshData, RenderSettings

JOINTS = 60
RINGS, SEGMENTS = 250, 60  # 249 * 60 * 2 = 29,880 triangles
CASES = [(1280, 720, 4), (512, 512, 0)]
SMOKE_CASES = [(64, 64, 4), (64, 64, 0)]
SHADES = ["lit", "unlit"]


def tube_mesh() -> MeshData:
    """An open tube along y in [-1, 1], radius 0.25, each ring weighted to its two nearest joints."""
    y = np.linspace(-1.0, 1.0, RINGS)
    angle = np.linspace(0.0, 2 * np.pi, SEGMENTS, endpoint=False)
    ring_y, ring_angle = np.meshgrid(y, angle, indexing="ij")
    normals = np.stack([np.cos(ring_angle), np.zeros_like(ring_angle), np.sin(ring_angle)], -1).reshape(-1, 3)
    positions = normals * 0.25 + np.stack([np.zeros_like(ring_y), ring_y, np.zeros_like(ring_y)], -1).reshape(-1, 3)
    grid = np.arange(RINGS * SEGMENTS).reshape(RINGS, SEGMENTS)
    a, b = grid[:-1], np.roll(grid[:-1], -1, axis=1)
    c, d = grid[1:], np.roll(grid[1:], -1, axis=1)
    indices = np.stack([a, c, b, b, c, d], -1).reshape(-1).astype(np.uint32)
    joint_position = (positions[:, 1] + 1.0) / 2.0 * (JOINTS - 1)
    lower = np.minimum(np.floor(joint_position), JOINTS - 2).astype(np.uint16)
    upper_weight = (joint_position - lower).astype(np.float32)
    joints = np.stack([lower, lower + 1, lower, lower], -1).astype(np.uint16)
    weights = np.stack([1 - upper_weight, upper_weight, 0 * upper_weight, 0 * upper_weight], -1)
    material = MaterialData(base_color=(0.8, 0.55, 0.4, 1.0), roughness=0.5)
    return MeshData(
        positions.astype(np.float32),
        indices,
        material,
        normals=normals.astype(np.float32),
        joints=joints,
        weights=weights.astype(np.float32),
    )


def bend_palettes(frames: int) -> np.ndarray:
    """(F, J, 4, 4) float32: joint j rotated about z by an angle that sways with the frame."""
    phase = np.arange(frames)[:, None] * 0.1 + np.arange(JOINTS)[None, :] * 0.05
    angle = 0.3 * np.sin(phase)
    cos, sin = np.cos(angle), np.sin(angle)
    palettes = np.zeros((frames, JOINTS, 4, 4), np.float32)
    palettes[..., 0, 0], palettes[..., 0, 1], palettes[..., 1, 0], palettes[..., 1, 1] = cos, -sin, sin, cos
    palettes[..., 2, 2] = palettes[..., 3, 3] = 1.0
    return palettes


def camera(aspect: float) -> tuple[np.ndarray, np.ndarray]:
    view = np.eye(4, dtype=np.float32)
    view[2, 3] = -3.0
    near, far, f = 0.1, 20.0, 1.0 / np.tan(np.radians(40.0) / 2)
    projection = np.array(
        [
            [f / aspect, 0, 0, 0],
            [0, f, 0, 0],
            [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)],
            [0, 0, -1, 0],
        ],
        np.float32,
    )
    return view, projection


def frames_per_second(ctx, mesh, palettes, size, shade, repeats: int, ground: Ground | None) -> tuple[float, float]:
    """Best frames/s over the repeats, and the least CPU time per frame (ms, all threads)."""
    width, height, msaa = size
    view, projection = camera(width / height)
    inputs = [FrameInputs(p, view, projection, (Draw(0, 0),), ground=ground) for p in palettes]
    best, least_cpu = 0.0, float("inf")
    with Renderer(
        ctx,
        RenderSettings(
            width, height, msaa=msaa, shade=shade, background=(0.05, 0.05, 0.05, 1.0), ground=ground is not None
        ),
    ) as renderer:
        renderer.upload([mesh])
        for _ in renderer.render_many(inputs[:10]):  # warm-up: compile, allocate, first frames
            pass
        for _ in range(repeats):
            start, start_cpu = time.perf_counter(), time.process_time()
            for _ in renderer.render_many(inputs):
                pass
            best = max(best, len(inputs) / (time.perf_counter() - start))
            least_cpu = min(least_cpu, (time.process_time() - start_cpu) / len(inputs) * 1000)
    return best, least_cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--ground", action="store_true", help="also draw the floor with its shadow")
    parser.add_argument("--smoke", action="store_true", help="64x64, 4 frames, one run: checks that the benchmark runs")
    args = parser.parse_args()
    if args.smoke:
        args.frames, args.repeats, args.ground = 4, 1, True
    ctx = create_context("auto")
    mesh = tube_mesh()
    palettes = bend_palettes(args.frames)
    print(f"{ctx.info['GL_RENDERER']}; {len(mesh.indices) // 3} triangles, {JOINTS} joints, {args.frames} frames")
    ground = Ground(height=-1.0, center=(0.0, 0.0, 0.0), radius=1.1) if args.ground else None
    for size in SMOKE_CASES if args.smoke else CASES:
        for shade in SHADES:
            fps, cpu = frames_per_second(ctx, mesh, palettes, size, shade, args.repeats, ground)
            print(f"{size[0]}x{size[1]} msaa {size[2]}  {shade:5s}  {fps:6.1f} frames/s  {cpu:5.1f} ms CPU/frame")
    ctx.release()


if __name__ == "__main__":
    main()
