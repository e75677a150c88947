"""Benchmark: clip sampling + world matrices for many frames.

    python benchmarks/bench_anim.py [--smoke]

Rows: Xbot.glb from ../shared/models (skipped when the loader or the file is missing) and
generated skeletons of 67 and 1,024 joints; one clip, and a 3-entry timeline with two blends.
Xbot also gets walk plus two masked layers (an upper-body override fading in, an additive pose
on the spine held with loop "once"), and walk in place (root motion). Prints the best of several
runs. Targets: under 50 ms for 1,000 Xbot-sized frames, linear in joints x frames; the two layers
at most 2.5x one clip. ``--smoke``: 10 frames, one run, rigs of 4 and 16 joints (checks that it runs).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from skinrender.anim import Layer, Timeline, TimelineEntry, evaluate_timeline, local_to_model, sample_clip, subtree_mask
from skinrender.anim.sample import clip_time
from skinrender.asset import Asset, Channel, Clip, Nodes
from skinrender.posing import world_poses
from skinrender.timeline_spec import parse_timeline

MODELS = Path(__file__).resolve().parents[1].parent / "shared" / "models"
FRAMES = 1000
FPS = 100.0
REPEATS = 9
JOINTS = (67, 1024)


def generated_rig(joints: int, seed: int = 0) -> tuple[Nodes, tuple[Clip, ...]]:
    """A random tree (depth about log2 of the joint count x 3) and 3 clips of 2 s at 30 keys/s, TRS on every joint."""
    rng = np.random.default_rng(seed)
    parent = np.array([-1] + [int(rng.integers(max(0, i - 4), i)) for i in range(1, joints)], dtype=np.int32)
    depth = np.zeros(joints, dtype=np.int32)
    for i in range(1, joints):
        depth[i] = depth[parent[i]] + 1
    # sorted by depth, as load_asset sorts every file's nodes
    order = np.argsort(depth, kind="stable")
    rank = np.empty(joints, dtype=np.int32)
    rank[order] = np.arange(joints)
    parent = np.where(parent[order] < 0, -1, rank[parent[order]]).astype(np.int32)
    depth = depth[order]
    rotation = np.tile([0.0, 0.0, 0.0, 1.0], (joints, 1))
    translation = rng.normal(size=(joints, 3))
    matrix = np.tile(np.eye(4), (joints, 1, 1))
    matrix[:, :3, 3] = translation
    nodes = Nodes(
        names=tuple(f"j{i}" for i in range(joints)),
        parent=parent,
        depth=depth,
        gltf_index=np.arange(joints, dtype=np.int32),
        sorted_index=np.arange(joints, dtype=np.int32),
        translation=translation,
        rotation=rotation,
        scale=np.ones((joints, 3)),
        matrix=matrix,
        has_matrix=np.zeros(joints, dtype=bool),
        in_scene=np.ones(joints, dtype=bool),
        weight_offset=np.zeros(joints, dtype=np.int32),
        weight_count=np.zeros(joints, dtype=np.int32),
        rest_weights=np.zeros(0),
    )
    keys = np.linspace(0.0, 2.0, 61)
    clips = []
    for index in range(3):
        channels = []
        for j in range(joints):
            q = rng.normal(size=(keys.size, 4))
            channels += [
                Channel(j, "translation", "LINEAR", keys, translation[j] + 0.1 * rng.normal(size=(keys.size, 3))),
                Channel(j, "rotation", "LINEAR", keys, q / np.linalg.norm(q, axis=1, keepdims=True)),
                Channel(j, "scale", "LINEAR", keys, 1.0 + 0.1 * rng.normal(size=(keys.size, 3))),
            ]
        clips.append(Clip(index, f"clip{index}", tuple(channels), 2.0))
    return nodes, tuple(clips)


def best_ms(fn, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best * 1e3


def measure(
    label: str, nodes: Nodes, clips: tuple[Clip, ...], frames: int, repeats: int
) -> list[tuple[str, int, int, float, float]]:
    times = np.arange(frames) / FPS
    clip = clips[0]
    one = lambda: local_to_model(nodes, sample_clip(clip, nodes, clip_time(times, clip.duration)))  # noqa: E731
    spec = ", ".join(f"#{clips[i].index}@{s}" for i, s in zip(range(3), ("0", "3+0.5", "6+1")))
    asset = Asset(path=label, nodes=nodes, meshes=(), skins=(), instances=(), materials=(), images=(), clips=clips)
    timeline = parse_timeline(spec, asset)
    blended = lambda: local_to_model(nodes, evaluate_timeline(timeline, nodes, times)[0])  # noqa: E731
    rows = []
    for what, fn in (("one clip", one), ("3-entry timeline", blended)):
        ms = best_ms(fn, repeats)
        rows.append((f"{label}, {what}", nodes.count, frames, ms, ms * 1e6 / (nodes.count * frames)))
    return rows


def layered(asset: Asset, frames: int, repeats: int) -> list[tuple[str, int, int, float, float]]:
    """Xbot: walk, an upper-body override (headShake from 0.5 s, 0.3 s blend) and sad_pose added to the spine."""
    nodes, names = asset.nodes, asset.nodes.names
    clip = {c.name: c.index for c in asset.clips}
    times = np.arange(frames) / FPS

    def mask(*joints: str) -> np.ndarray:
        return subtree_mask(nodes, np.array([names.index(j) for j in joints])).astype(np.float64)

    upper = Layer((TimelineEntry(clip["headShake"], start=0.5, blend=0.3),), mask("mixamorig:Spine1"), name="upper")
    pose = Layer((TimelineEntry(clip["sad_pose"], loop="once"),), mask("mixamorig:Spine"), "additive", name="sad")
    walk = (TimelineEntry(clip["walk"]),)
    stack = Timeline(walk, (upper, pose), asset.clips)
    in_place = Timeline(walk, clips=asset.clips, root_motion="in-place")
    two = lambda: local_to_model(nodes, evaluate_timeline(stack, nodes, times)[0])  # noqa: E731
    still = lambda: world_poses(asset, in_place, times)  # noqa: E731
    rows = []
    for what, fn in (("walk + 2 masked layers", two), ("walk in place", still)):
        ms = best_ms(fn, repeats)
        rows.append((f"Xbot.glb, {what}", nodes.count, frames, ms, ms * 1e6 / (nodes.count * frames)))
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--smoke", action="store_true", help="tiny sizes, one run: checks that the benchmark runs")
    args = parser.parse_args()
    frames, repeats, sizes = (10, 1, (4, 16)) if args.smoke else (FRAMES, REPEATS, JOINTS)
    rows = []
    xbot = MODELS / "Xbot.glb"
    try:
        from skinrender.gltf import load_asset
    except ImportError:
        load_asset = None
    if load_asset is None or not xbot.is_file():
        print(f"skipped Xbot row: {'no loader' if load_asset is None else f'{xbot} not found'}")
    else:
        asset = load_asset(str(xbot))
        rows += measure("Xbot.glb", asset.nodes, asset.clips, frames, repeats)
        rows += layered(asset, frames, repeats)
    for joints in sizes:
        rows += measure(f"generated {joints} joints", *generated_rig(joints), frames, repeats)
    print(f"{'case':<40s}{'nodes':>7s}{'frames':>8s}{'ms':>10s}{'ns/(node*frame)':>18s}")
    for label, n, f, ms, per in rows:
        print(f"{label:<40s}{n:>7d}{f:>8d}{ms:>10.1f}{per:>18.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
