"""Benchmark: load time and world-matrix time against hierarchy depth.

    python benchmarks/bench_hierarchy.py [DEPTH ...] [--smoke]

Each row is one chain of N nodes (node i the parent of node i + 1), written as .gltf and loaded
with ``load_asset``; then the world matrices of 8 rest-pose frames. Target: both grow linearly
with depth, and a 1,000,000-node chain loads in seconds (before: 100,000 nodes took ~4 minutes,
because node building and scene membership made one pass over every node per depth level).
Pass depths as arguments to choose the rows (default 1000 10000 100000 1000000); ``--smoke``:
depths 10 and 100 (checks that it runs).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from skinrender.anim.hierarchy import local_to_model
from skinrender.anim.sample import rest_pose
from skinrender.gltf import Limits, load_asset
from tests.fixtures.builders import chain_document

FRAMES = 8


def main(depths: list[int]) -> None:
    print(f"| depth | file MB | load s | load us/node | world ({FRAMES} frames) s | world us/node |")
    print("|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as folder:
        for depth in depths:
            path = Path(folder) / f"chain{depth}.gltf"
            path.write_text(json.dumps(chain_document(depth)))
            started = time.perf_counter()
            asset = load_asset(path, limits=Limits(max_nodes=max(depth, Limits().max_nodes)))
            loaded = time.perf_counter() - started
            assert int(asset.nodes.depth.max()) == depth - 1 and asset.nodes.in_scene.all()
            pose = rest_pose(asset.nodes, FRAMES)
            started = time.perf_counter()
            world = local_to_model(asset.nodes, pose)
            posed = time.perf_counter() - started
            assert world[0, -1, 1, 3] == depth  # node i sits at y = i + 1
            size = path.stat().st_size / 1e6
            print(
                f"| {depth:,} | {size:.1f} | {loaded:.2f} | {1e6 * loaded / depth:.1f} | {posed:.2f} | "
                f"{1e6 * posed / depth:.1f} |",
                flush=True,
            )
            del asset, pose, world


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("depths", type=int, nargs="*", default=[1000, 10000, 100000, 1000000])
    parser.add_argument("--smoke", action="store_true", help="depths 10 and 100: checks that the benchmark runs")
    args = parser.parse_args()
    main([10, 100] if args.smoke else args.depths)
