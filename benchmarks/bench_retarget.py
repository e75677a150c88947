"""Benchmark: retargeting a mocap clip of 1,000 frames onto Xbot, against posing Xbot's own walk.

    python benchmarks/bench_retarget.py [--smoke]

Mocap clips: ../shared/bvh/mocap_xzy.bvh (Z-up, 75 frames) with its frames repeated to 1,000 in
a temporary file, read by ``load_bvh``; and Michelle's SambaDance (../shared/models) resampled at
1,000 frames, every animated joint keyed at every frame as in a BVH file. Rows: Xbot's walk
sampled with world matrices for 1,000 frames (the baseline); each mocap clip retargeted onto Xbot
(``retarget_clip``: sampling and posing the source, the transfer, the new clip's keys; for the BVH
file also finding which way it is up); the retargeted clip then posed for 1,000 frames. Target:
retargeting at most 2x the baseline. Without ../shared the embedded dancer's hip-hop stands in
for both rigs (the numbers then say only that it runs). Prints the best of several runs.
``--smoke``: 10 frames, one run.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from bench_anim import best_ms
from skinrender.anim import local_to_model, sample_clip
from skinrender.anim.retarget import retarget_clip
from skinrender.anim.roles import find_roles
from skinrender.anim.sample import clip_time
from skinrender.asset import Asset, Channel, Clip
from skinrender.bvh import load_bvh
from skinrender.bvh.up import motion_direction, rest_direction, up_rotation
from skinrender.limits import Limits
from skinrender.loading import load_model

MODELS = Path(__file__).resolve().parents[1].parent / "shared" / "models"
BVH = MODELS.parent / "bvh" / "mocap_xzy.bvh"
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


def repeated_bvh(path: Path, frames: int, folder: str) -> Path:
    """A copy of the BVH file ``path`` whose motion repeats its frames up to ``frames`` of them."""
    text = path.read_text()
    head, motion = text.split("MOTION", 1)
    lines = [line for line in motion.strip().splitlines()[2:] if line.strip()]
    rows = [lines[i % len(lines)] for i in range(frames)]
    frame_time = next(line for line in motion.splitlines() if line.startswith("Frame Time"))
    out = Path(folder) / f"{path.stem}_{frames}.bvh"
    out.write_text(f"{head}MOTION\nFrames: {frames}\n{frame_time}\n" + "\n".join(rows) + "\n")
    return out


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
    rows = [(f"{names[0]}: sample + world matrices", baseline)]
    if BVH.is_file() and target is not source:
        with tempfile.TemporaryDirectory() as folder:
            capture = load_bvh(str(repeated_bvh(BVH, frames, folder)), Limits())
        motion, roles = capture.clips[0], find_roles(capture.nodes)

        def retarget_bvh() -> Clip:
            hips, head = roles["hips"], roles["head"]
            up_rest = up_rotation(rest_direction(capture.nodes, hips, head))
            up_motion = up_rotation(motion_direction(capture, motion, hips, head))
            return retarget_clip(
                motion,
                capture.nodes,
                target.nodes,
                roles,
                target_roles,
                index=0,
                name="bvh",
                up_rest=up_rest,
                up_motion=up_motion,
            )

        rows.append(
            (
                f"{BVH.name} at {frames} frames ({len(motion.channels)} channels) retargeted onto Xbot",
                best_ms(retarget_bvh, repeats),
            )
        )
    else:
        print(f"skipped the BVH row: {BVH} not found")
    rows += [
        (f"{names[1]} ({len(clip.channels)} channels) retargeted onto {names[2]}", best_ms(retarget, repeats)),
        ("the retargeted clip: sample + world matrices", best_ms(pose(target.nodes, retargeted), repeats)),
    ]
    print("| case | frames | ms | x baseline |\n|---|---:|---:|---:|")
    for label, ms in rows:
        print(f"| {label} | {frames} | {ms:.1f} | {ms / baseline:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
