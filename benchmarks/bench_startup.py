"""Start-up benchmarks: where a still's time goes (issue 24), and the first frame by frame count (issue 14).

    python benchmarks/bench_startup.py [--repeats 7] [--counts 100 10000 10000000] [--turntable] [--smoke]

1. A still, whole process: ``skinrender Fox.glb --size 512x512 --frames 1 --out x.png`` (Fox from
   ../shared/models, else the embedded dancer), lit, as a user runs it: first as the plain command
   (best and median wall seconds of the repeats: the issue's target is under 0.5 s on the 2-core
   llvmpipe machine), then the same command once more per repeat with each stage timed in the
   process: interpreter start (until the first line of the script runs), imports (``skinrender.cli``
   and the modules of the stages timed), model load, GL context, shader compilation, the
   environment's prefiltered light (read or computed), the lit view's textures, mesh and texture
   upload (less the shaders compiled there), the first frame (render and readback), PNG encode,
   the rest of ``main`` (arguments, job, timeline, camera, writer), and exit (from ``main``
   returning to the process gone). The stages of the fastest timed run are printed.
   ``python -X importtime -c "import skinrender.cli"`` lists the imports one by one.
2. The first frame of a 1280x720 lit job of Fox (MSAA 4, 100 frames of Walk), seconds from ``main``
   to the first written frame in a process that has imported ``skinrender.cli`` (the issue's
   target: at most 0.3 s), best of the repeats.
3. By frame count: the embedded dancer's "hip-hop" (64x64, no MSAA, PNG frames into a temporary
   folder) through ``skinrender.cli.main``; a progress callback stops the job once the first frame
   is written (the job is otherwise the full N-frame job: a sequence of N frames and a camera for
   all of them). Reported per count: the median seconds from ``main`` to the first frame over the
   repeats (at most 3), and the process's peak memory (VmHWM, not ru_maxrss, which Linux carries
   over from the parent). Targets: the largest count within 2x the time and within 10 % the memory
   of the smallest.

Every child runs with bytecode caching on (as an installed package has its .pyc files) after one
untimed warm-up run. ``--smoke``: the dancer at 64x64, counts 10 and 1,000, one run each (checks
that it runs; its numbers measure nothing).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MODELS = Path(__file__).resolve().parents[2] / "shared" / "models"

CHILD = r"""
import json, sys, time
import skinrender.pipeline as pipeline
from skinrender.cli import main

count, folder, turntable, extra = int(sys.argv[1]), sys.argv[2], sys.argv[3] == "1", sys.argv[4:]
seen = {}
real_run = pipeline.run

def first_frame_run(job, **kwargs):
    def progress(done, total):
        seen["first"] = time.perf_counter() - started
        seen["total"] = total
        raise KeyboardInterrupt  # the first frame is written: stop here
    return real_run(job, **{**kwargs, "progress": progress})

pipeline.run = first_frame_run
argv = ["--anim", "hip-hop", "--frames", str(count), "--size", "64x64", "--msaa", "0", "--out", folder + "/",
        "--overwrite", "--quiet", "--limit", f"max_frames={max(count, 1_000_000)}"]
argv += (["--turntable"] if turntable else []) + extra
started = time.perf_counter()
code = main(argv)
status = open("/proc/self/status").read()
peak = int(next(line for line in status.splitlines() if line.startswith("VmHWM")).split()[1]) / 1024
print(json.dumps({"code": code, "seconds": seen.get("first"), "total": seen.get("total"), "peak_mb": peak}))
"""

# The still, each stage timed where it runs: the wrapped functions are those the stages run in,
# patched where the pipeline looks them up.
STAGES_CHILD = r"""
import json, sys, time
entered = time.perf_counter()
import skinrender.cli
import skinrender.output.png as png_output
import skinrender.pipeline as pipeline
import skinrender.renderer.device as device
import skinrender.renderer.ibl as ibl
import skinrender.renderer.renderer as renderer
import skinrender.renderer.shaders as shaders
imported = time.perf_counter()
spent = {}

def timed(name, function):
    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            spent[name] = spent.get(name, 0.0) + time.perf_counter() - t0
    return wrapper

environment = timed("environment", pipeline.prefiltered_environment)
pipeline.prefiltered_environment = ibl.prefiltered_environment = environment
pipeline.load_model = timed("load", pipeline.load_model)
device.create_context = timed("context", device.create_context)
shaders.ProgramCache._compile = timed("shaders", shaders.ProgramCache._compile)
ibl.EnvironmentLight.__init__ = timed("light", ibl.EnvironmentLight.__init__)
renderer.Renderer.upload = timed("upload", renderer.Renderer.upload)
renderer.Renderer._render = timed("frame", renderer.Renderer._render)
renderer.Renderer._collect = timed("readback", renderer.Renderer._collect)
png_output.encode_png = timed("encode", png_output.encode_png)
called = time.perf_counter()
code = skinrender.cli.main(sys.argv[1:])
returned = time.perf_counter()
print(json.dumps({"code": code, "entered": entered, "imports": imported - entered, "main": returned - called,
                  "returned": returned, **spent}), flush=True)
"""
STAGES = (  # (label, key): the keys of STAGES_CHILD, "start", "exit" and "other" measured around them
    ("interpreter start", "start"),
    ("imports", "imports"),
    ("model load", "load"),
    ("GL context", "context"),
    ("shader compilation", "shaders"),
    ("environment: prefiltered light", "environment"),
    ("lit view's textures", "light"),
    ("mesh and texture upload", "upload"),
    ("first frame: render + readback", "frame"),
    ("PNG encode", "encode"),
    ("rest of main (arguments, job, camera, writer)", "other"),
    ("exit", "exit"),
)


def child_environment() -> dict[str, str]:
    """This environment with bytecode caching on: an installed package has its .pyc files."""
    return {key: value for key, value in os.environ.items() if key != "PYTHONDONTWRITEBYTECODE"}


def still_arguments(model: str | None, size: str, out: str) -> list[str]:
    return [*([model] if model else []), "--size", size, "--frames", "1", "--out", out, "--overwrite", "--quiet"]


def run_still(arguments: list[str]) -> float:
    """Wall seconds of one plain ``skinrender`` process."""
    started = time.perf_counter()
    subprocess.run([sys.executable, "-m", "skinrender", *arguments], check=True, env=child_environment())
    return time.perf_counter() - started


def run_still_stages(arguments: list[str]) -> dict[str, float]:
    """Seconds per stage (STAGES) of one still."""
    started = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-c", STAGES_CHILD, *arguments],
        check=True,
        capture_output=True,
        text=True,
        env=child_environment(),
    ).stdout
    ended = time.perf_counter()
    result = json.loads(out.strip().splitlines()[-1])
    if result["code"] != 0:
        raise SystemExit(f"the still failed: {result}")
    stages = {key: result.get(key, 0.0) for _, key in STAGES}
    stages["upload"] -= stages["shaders"]  # the upload compiles the mesh's programs
    stages["frame"] += stages.pop("readback", 0.0) + result.get("readback", 0.0)
    inside = ("load", "context", "shaders", "environment", "light", "upload", "frame", "encode")
    stages["other"] = result["main"] - sum(stages[key] for key in inside)
    stages["start"] = result["entered"] - started
    stages["exit"] = ended - result["returned"]
    stages["total"] = ended - started
    return stages


def still_tables(model: str | None, size: str, repeats: int) -> None:
    with tempfile.TemporaryDirectory() as folder:
        arguments = still_arguments(model, size, os.path.join(folder, "still.png"))
        run_still(arguments)  # warm-up: writes the bytecode caches, fills the file cache
        walls = sorted(run_still(arguments) for _ in range(repeats))
        runs = [run_still_stages(arguments) for _ in range(repeats)]
    best = min(runs, key=lambda run: run["total"])
    name = os.path.basename(model) if model else "the dancer"
    print(f"\nA {size} lit still of {name}, whole process ({repeats} runs):")
    print(f"plain command: best {walls[0]:.3f} s, median {statistics.median(walls):.3f} s")
    print("| stage | seconds (fastest timed run) |")
    print("|---|---:|")
    for label, key in STAGES:
        print(f"| {label} | {best[key]:.3f} |")
    print(f"| whole process, timed | {best['total']:.3f} |", flush=True)


def measure(count: int, turntable: bool, extra: list[str] = ()) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        out = subprocess.run(
            [sys.executable, "-c", CHILD, str(count), folder, "1" if turntable else "0", *extra],
            check=True,
            capture_output=True,
            text=True,
            env=child_environment(),
        ).stdout
    result = json.loads(out.strip().splitlines()[-1])
    if result["code"] != 130 or result["total"] != count:
        raise SystemExit(f"{count} frames: unexpected run {result}")
    return result


def first_frame_table(model: str | None, size: str, repeats: int) -> None:
    """The first frame of a lit job of ``model`` (MSAA 4), from main, after import."""
    extra = [model, "--anim", "Walk"] if model else []  # given after, these win over the count table's
    extra += ["--size", size, "--msaa", "4", "--shade", "lit"]
    measure(100, False, extra)  # warm-up
    seconds = min(measure(100, False, extra)["seconds"] for _ in range(repeats))
    name = os.path.basename(model) if model else "the dancer"
    print(f"\nfirst frame of a {size} lit job of {name} (100 frames), from main after import: {seconds:.3f} s (best)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--counts", type=int, nargs="+", default=[100, 10_000, 10_000_000])
    parser.add_argument("--repeats", type=int, default=7, help="runs per still table (the count table: at most 3)")
    parser.add_argument("--turntable", action="store_true", help="a turntable camera (a view per frame)")
    parser.add_argument("--smoke", action="store_true", help="2 small counts, one run: checks that the benchmark runs")
    args = parser.parse_args()
    fox = MODELS / "Fox.glb"
    model = str(fox) if fox.is_file() and not args.smoke else None
    if args.smoke:
        args.counts, args.repeats = [10, 1000], 1
    print(f"{platform.node()}: {platform.processor() or platform.machine()}, Python {platform.python_version()}")
    print(f"load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    still_tables(model, "64x64" if args.smoke else "512x512", args.repeats)
    first_frame_table(model, "64x64" if args.smoke else "1280x720", args.repeats)
    print()
    print("| frames | first frame (s, median) | peak memory (MB) |")
    print("|---:|---:|---:|")
    rows = []
    for count in args.counts:
        runs = [measure(count, args.turntable) for _ in range(min(args.repeats, 3))]
        seconds = statistics.median(r["seconds"] for r in runs)
        peak = max(r["peak_mb"] for r in runs)
        rows.append((count, seconds, peak))
        print(f"| {count:,} | {seconds:.3f} | {peak:.1f} |", flush=True)
    (small, t0, m0), (large, t1, m1) = rows[0], rows[-1]
    print(
        f"{large:,} vs {small:,} frames: {t1 / t0:.2f}x the time (target <= 2x), "
        f"{100 * (m1 / m0 - 1):+.1f} % memory (target within 10 %)"
    )


if __name__ == "__main__":
    main()
