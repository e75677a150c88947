"""Render and output benchmark (issues: renderer speed, outputs and speed).

    python benchmarks/bench_render.py [--frames 240] [--quick] [--memory] [--smoke]

For each model (Fox.glb "Walk" from ../shared/models when present, and the embedded dancer) and
each size (1280x720 MSAA 4, 512x512 no MSAA) it measures, in one run:

- render:  render + readback only, frames discarded (the renderer's throughput)
- encode:  the same frames, rendered once beforehand, through the same writer with no rendering
- png / exr / mp4: the whole pipeline (pose, render, readback, encode, write)

so skinrender's own overhead is a ratio that holds on a noisy machine. ``--memory`` also runs an
mp4 render of 100 and 10,000 frames in subprocesses and compares their peak RSS. ``--smoke``
(checks that it runs): 4 frames at 64x64 with and without MSAA, and ``--memory`` at 2 and 8 frames.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from skinrender.job import ImageSpec, OutputSpec, RenderJob, TimeSpec
from skinrender.output import open_writer
from skinrender.output.targets import parse_target, plan_outputs
from skinrender.pipeline import prepare, render_settings, run
from skinrender.renderer import RenderDevice

MODELS = Path(__file__).resolve().parents[2] / "shared" / "models"
SIZES = [(1280, 720, 4), (512, 512, 0)]
SMOKE_SIZES = [(64, 64, 4), (64, 64, 0)]
MEMORY_FRAMES = (100, 10_000)  # the two mp4 renders whose peak memory --memory compares
OUTPUTS = {"png": "frames/", "exr": "frames/####.exr", "mp4": "out.mp4"}
ENCODE_DISTINCT = 24  # distinct frames kept in memory for the encode-only run, cycled


def scenarios() -> list[tuple[str, str | None, str]]:
    found = [("dancer", None, "hip-hop")]
    if (MODELS / "Fox.glb").exists():
        found.insert(0, ("Fox Walk", str(MODELS / "Fox.glb"), "Walk"))
    return found


def make_job(model, anim, size, frames, out) -> RenderJob:
    w, h, msaa = size
    return RenderJob(
        model=model,
        timeline=anim,
        output=OutputSpec(path=out, existing="overwrite"),
        time=TimeSpec(fps=30, frames=frames),
        image=ImageSpec(width=w, height=h, msaa=msaa),
    )


def render_only(job: RenderJob, wants: str) -> tuple[float, list[np.ndarray]]:
    prepared = prepare(job)
    kept = []
    with RenderDevice(job.backend, job.device) as device:
        renderer = device.renderer(render_settings(job, prepared, wants))
        renderer.upload(prepared.draw_list.meshes)
        t0 = time.perf_counter()
        for frame in renderer.render_many(prepared.frame_inputs(prepared.plan.indices)):
            if len(kept) < ENCODE_DISTINCT:
                kept.append(frame.rgba.copy())
        return time.perf_counter() - t0, kept


def encode_only(job: RenderJob, frames: list[np.ndarray], count: int) -> float:
    target = parse_target(job.output.path, frame_count=count)
    plan_outputs(target, range(count), "overwrite")  # creates the folder
    t0 = time.perf_counter()
    with open_writer(
        target, fps=30, width=job.image.width, height=job.image.height, alpha=False, spec=job.output
    ) as writer:
        for i in range(count):
            writer.write(i, frames[i % len(frames)])
        writer.close()
    return time.perf_counter() - t0


def end_to_end(job: RenderJob) -> float:
    t0 = time.perf_counter()
    run(job)
    return time.perf_counter() - t0


def peak_rss_mb(frames: int, folder: str) -> float:
    # VmHWM, not ru_maxrss: Linux carries ru_maxrss over from the parent through fork and exec
    code = (
        "from skinrender.cli import main; "
        f"main(['--anim', 'hip-hop', '--frames', '{frames}', '--size', '128x128', '--msaa', '0', "
        f"'--out', '{folder}/m{frames}.mp4', '--overwrite', '--quiet']); "
        "print(next(line for line in open('/proc/self/status') if line.startswith('VmHWM')))"
    )
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    return int(out.split()[-2]) / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=240)
    parser.add_argument("--quick", action="store_true", help="only the first model and size")
    parser.add_argument("--memory", action="store_true", help="also compare peak memory for 100 vs 10,000 frames")
    parser.add_argument("--smoke", action="store_true", help="tiny sizes and counts: checks that the benchmark runs")
    args = parser.parse_args()
    sizes, memory_frames = SIZES, MEMORY_FRAMES
    if args.smoke:
        args.frames, args.memory, sizes, memory_frames = 4, True, SMOKE_SIZES, (2, 8)

    print(f"# {args.frames} frames, cpu count {os.cpu_count()}; fps = frames per second")
    print("# bound: the throughput when rendering and encoding share the same cores, 1 / (1/render + 1/encode);")
    print("# steady: end to end without the start-up (load, camera pass, GL context, shader compile)")
    print(
        f"{'scenario':<30} {'fmt':>4} {'render':>7} {'encode':>7} {'bound':>7} {'e2e':>7} {'steady':>7} "
        f"{'steady/bound':>12} {'start s':>7}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for name, model, anim in scenarios()[: 1 if args.quick else None]:
            for size in sizes[: 1 if args.quick else None]:
                label = f"{name} {size[0]}x{size[1]} msaa{size[2]}"
                job = make_job(model, anim, size, args.frames, "")
                rendered = {wants: render_only(job, wants) for wants in ("srgb8", "linear")}
                for fmt, out in OUTPUTS.items():
                    job_fmt = replace(job, output=replace(job.output, path=f"{tmp}/{fmt}/{out}"))
                    seconds, frames = rendered["linear" if fmt == "exr" else "srgb8"]
                    render_fps = args.frames / seconds
                    encode_fps = args.frames / encode_only(job_fmt, frames, args.frames)
                    bound = 1.0 / (1.0 / render_fps + 1.0 / encode_fps)
                    startup = end_to_end(
                        replace(
                            job_fmt,
                            time=replace(job.time, frames=1),
                            output=replace(job_fmt.output, path=f"{tmp}/one/{out}"),
                        )
                    )
                    e2e = end_to_end(job_fmt)
                    # a few frames end to end may take no longer than the start-up: no steady rate then
                    steady = args.frames / (e2e - startup) if e2e > startup else float("nan")
                    print(
                        f"{label:<30} {fmt:>4} {render_fps:7.1f} {encode_fps:7.1f} {bound:7.1f} "
                        f"{args.frames / e2e:7.1f} {steady:7.1f} {steady / bound:12.2f} {startup:7.2f}",
                        flush=True,
                    )
        if args.memory:
            (few, many), (small, large) = memory_frames, (peak_rss_mb(n, tmp) for n in memory_frames)
            print(
                f"peak RSS mp4 128x128: {few:,} frames {small:.0f} MB, {many:,} frames {large:.0f} MB "
                f"({(large / small - 1) * 100:+.1f}%)"
            )


if __name__ == "__main__":
    main()
