"""Benchmark: parsing a BVH file (``read_bvh``: text to checked arrays) and loading it into an Asset
(``load_bvh``: that, then Euler angles to quaternions and the clip's channels).

    python benchmarks/bench_bvh.py [FRAMES ...] [--smoke]

Each row is a generated capture of a 24-joint rig with 6 root and 3 joint channels (75 numbers a
frame, written with 4 decimals, like real exports), parsed and loaded 3 times each; the best wall
clock and CPU times (CPU time is what it costs on a machine shared with other work).
Target: a 100,000-frame file (about 67 MB) parsed in under 1 s. Pass frame counts as arguments to choose
the rows (default 10000 100000); ``--smoke``: 1000 frames (checks that it runs).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from skinrender.bvh import load_bvh, read_bvh
from skinrender.limits import Limits

JOINTS = 24
REPEATS = 3
ORDERS = ("Zrotation Xrotation Yrotation", "Xrotation Zrotation Yrotation", "Yrotation Xrotation Zrotation")


def capture(frames: int) -> str:
    """A chain of JOINTS joints under a 6-channel root, with random motion over ``frames`` frames."""
    text = ["HIERARCHY", "ROOT Hips", "{", "OFFSET 0 0 0", "CHANNELS 6 Xposition Yposition Zposition " + ORDERS[0]]
    for j in range(1, JOINTS):
        text += [f"JOINT Joint{j}", "{", f"OFFSET 0 {4 + j % 3}.25 0.5", f"CHANNELS 3 {ORDERS[j % 3]}"]
    text += ["End Site", "{", "OFFSET 0 3 0", "}"] + ["}"] * JOINTS
    text += ["MOTION", f"Frames: {frames}", "Frame Time: 0.008333"]
    # A block of distinct rows repeated: writing 7.5 million formatted numbers would take longer
    # than the benchmark itself.
    rows = np.random.default_rng(1).uniform(-180, 180, (min(frames, 1000), 3 + 3 * JOINTS))
    block = [" ".join(f"{v:.4f}" for v in row) for row in rows]
    whole, rest = divmod(frames, len(block))
    body = "\n".join(block * whole + block[:rest])
    return "\n".join(text) + "\n" + body + "\n"


def main(counts: list[int]) -> None:
    print("| frames | joints | file MB | parse s | parse CPU s | load s | load CPU s |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as folder:
        for frames in counts:
            path = Path(folder) / f"capture{frames}.bvh"
            path.write_text(capture(frames))
            parse = parse_cpu = best = cpu = np.inf
            for _ in range(REPEATS):
                started, used = time.perf_counter(), time.process_time()
                assert read_bvh(str(path), Limits()).frame_count == frames
                parse = min(parse, time.perf_counter() - started)
                parse_cpu = min(parse_cpu, time.process_time() - used)
                started, used = time.perf_counter(), time.process_time()
                asset = load_bvh(str(path), Limits())
                best = min(best, time.perf_counter() - started)
                cpu = min(cpu, time.process_time() - used)
            (clip,) = asset.clips
            assert len(clip.channels) == JOINTS + 1 and len(clip.channels[0].times) == frames
            size = path.stat().st_size / 1e6
            print(
                f"| {frames:,} | {JOINTS} | {size:.1f} | {parse:.3f} | {parse_cpu:.3f} | {best:.3f} | {cpu:.3f} |",
                flush=True,
            )
            del asset


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("frames", type=int, nargs="*", default=[10000, 100000])
    parser.add_argument("--smoke", action="store_true", help="1000 frames: checks that the benchmark runs")
    args = parser.parse_args()
    main([1000] if args.smoke else args.frames)
