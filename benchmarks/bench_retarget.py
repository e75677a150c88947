"""Benchmark: retargeting a mocap clip of 1,000 frames onto Xbot, against posing Xbot's own walk.

    python benchmarks/bench_retarget.py [--smoke]

The mocap clip is Michelle's SambaDance (../shared/models) resampled at 1,000 frames, every
animated joint keyed at every frame, as a BVH file is (until BVH files load, this stands in for
one). Rows: Xbot's walk sampled with world matrices for 1,000 frames (the baseline), the mocap
clip retargeted onto Xbot (``retarget_clip``: sampling and posing the source, the transfer, the
new clip's keys), and the retargeted clip then posed for 1,000 frames. Target: retargeting at most
2x the baseline. Without ../shared the embedded dancer's hip-hop stands in for both rigs (the
numbers then say only that it runs). Prints the best of several runs. ``--smoke``: 10 frames, one run.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from skinrender.anim import local_to_model, sample_clip
from skinrender.anim.retarget import retarget_clip
from skinrender.anim.roles import find_roles
from skinrender.anim.sample import clip_time
from skinrender.asset import Asset, Channel, Clip
from skinrender.limits import Limits
from skinrender.loading import load_model

MODELS = Path(__file__).resolve().parents[1].parent / "shared" / "models"
FRAMES = 1000
FPS = 100.0
REPEATS = 9


def mocap(asset: Asset, clip: Clip, frames: int) -> Clip:
    """``clip`` resampled at ``frames`` evenly spaced times: every animated joint keyed at each."""
    times = np.linspace(0.0, clip.duration, frames)
    pose = sample_clip(clip, asset.nodes, times)
    rotated = sorted({c.node for c in clip.channels if c.path == "rotation"})
    moved = sorted({c.node for c in clip.channels if c.path == "translation"})
    channels = [Channel(n, "rotation", "LINEAR", times, pose.rotation[:, n].copy()) for n in rotated]
    channels += [Channel(n, "translation", "LINEAR", times, pose.translation[:, n].copy()) for n in moved]
    return Clip(0, f"{clip.name} at {frames} frames", tuple(channels), clip.duration)


def best_ms(fn, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best * 1e3


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--smoke", action="store_true", help="10 frames, one run: checks that the benchmark runs")
    args = parser.parse_args()
    frames, repeats = (10, 1) if args.smoke else (FRAMES, REPEATS)
    xbot, michelle = MODELS / "Xbot.glb", MODELS / "Michelle.glb"
    if xbot.is_file() and michelle.is_file():
        target, source = load_model(str(xbot), Limits()), load_model(str(michelle), Limits())
        own = next(c for c in target.clips if c.name == "walk")
        taken = next(c for c in source.clips if c.name == "SambaDance")
        names = ("Xbot walk", "Michelle SambaDance", "Xbot")
    else:
        print(f"Xbot.glb or Michelle.glb not found in {MODELS}: the embedded dancer stands in for both")
        target = source = load_model(None, Limits())
        own = taken = target.clips[0]
        names = (f"dancer {own.name}", f"dancer {taken.name}", "the dancer")
    clip = mocap(source, taken, frames)
    source_roles, target_roles = find_roles(source.nodes, source.skins), find_roles(target.nodes, target.skins)
    times = np.arange(frames) / FPS

    def retarget() -> Clip:
        return retarget_clip(clip, source.nodes, target.nodes, source_roles, target_roles, index=0, name="mocap")

    def pose(nodes, played: Clip):
        return lambda: local_to_model(nodes, sample_clip(played, nodes, clip_time(times, played.duration)))

    retargeted = retarget()
    baseline = best_ms(pose(target.nodes, own), repeats)
    rows = [
        (f"{names[0]}: sample + world matrices", baseline),
        (f"{names[1]} ({len(clip.channels)} channels) retargeted onto {names[2]}", best_ms(retarget, repeats)),
        ("the retargeted clip: sample + world matrices", best_ms(pose(target.nodes, retargeted), repeats)),
    ]
    print("| case | frames | ms | x baseline |\n|---|---:|---:|---:|")
    for label, ms in rows:
        print(f"| {label} | {frames} | {ms:.1f} | {ms / baseline:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
