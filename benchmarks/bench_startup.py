"""Start-up benchmark (issue 14 item 1): time to the first written frame and peak memory, by frame count.

    python benchmarks/bench_startup.py [--counts 100 10000 10000000] [--repeats 3] [--turntable] [--smoke]

Each run is a fresh process rendering the embedded dancer's "hip-hop" (64x64, no MSAA, PNG frames
into a temporary folder) through ``skinrender.cli.main``, the way a user starts a job: it loads
the model, plans the frames, places the auto camera and writes frame 0. A progress callback stops
the job once the first frame is written (the job is otherwise the full N-frame job: a sequence of N
frames and a camera for all of them). Reported per count: the median seconds from ``main`` to the
first frame over the repeats, and the process's peak memory (VmHWM, not ru_maxrss, which Linux
carries over from the parent). Targets: the largest count within 2x the time and within 10 % the
memory of the smallest. ``--smoke``: counts 10 and 1,000, one run each (checks that it runs).
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import tempfile

CHILD = r"""
import json, sys, time
import skinrender.pipeline as pipeline
from skinrender.cli import main

count, folder, turntable = int(sys.argv[1]), sys.argv[2], sys.argv[3] == "1"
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
argv += ["--turntable"] if turntable else []
started = time.perf_counter()
code = main(argv)
status = open("/proc/self/status").read()
peak = int(next(line for line in status.splitlines() if line.startswith("VmHWM")).split()[1]) / 1024
print(json.dumps({"code": code, "seconds": seen.get("first"), "total": seen.get("total"), "peak_mb": peak}))
"""


def measure(count: int, turntable: bool) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        out = subprocess.run(
            [sys.executable, "-c", CHILD, str(count), folder, "1" if turntable else "0"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    result = json.loads(out.strip().splitlines()[-1])
    if result["code"] != 130 or result["total"] != count:
        raise SystemExit(f"{count} frames: unexpected run {result}")
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--counts", type=int, nargs="+", default=[100, 10_000, 10_000_000])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--turntable", action="store_true", help="a turntable camera (a view per frame)")
    parser.add_argument("--smoke", action="store_true", help="2 small counts, one run: checks that the benchmark runs")
    args = parser.parse_args()
    if args.smoke:
        args.counts, args.repeats = [10, 1000], 1
    print(f"{platform.node()}: {platform.processor() or platform.machine()}, Python {platform.python_version()}")
    print("| frames | first frame (s, median) | peak memory (MB) |")
    print("|---:|---:|---:|")
    rows = []
    for count in args.counts:
        runs = [measure(count, args.turntable) for _ in range(args.repeats)]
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
