"""Benchmark: peak memory of the budget cases of issue 16.

    python benchmarks/bench_budgets.py [--smoke]

Each case is a tiny file (or pair of images) that used to ask for gigabytes. It runs in a fresh
process, and the row shows that process's peak resident memory (VmHWM) above the baseline of a
process that only imports skinrender, next to what the case asked for before the budgets.
Target: every case stays under its budget (most are refused before anything is allocated).
``--smoke`` (checks that it runs) shrinks the cases that are costly to make: a 256^2 image, a chain
of 1,000 nodes and a diff of 256^2 images; the rows then describe the full cases, not what ran.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))


def peak_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def _strip():
    from fixtures import builders

    gltf = builders.two_bone_strip()
    return builders.as_dict(gltf), gltf.binary_blob()


SIDES = {"image": 2048, "chain": 100_000, "diff": 4096}  # the costly inputs' sizes (--smoke: SMOKE)
SMOKE = {"image": 256, "chain": 1000, "diff": 256}


def make_cases(folder: Path, sides: dict[str, int]) -> dict[str, tuple[str, str]]:
    """name -> (what it asked for before, the budget that bounds it); writes the files of ``sides``' sizes."""
    import imageio.v3 as iio
    import numpy as np

    from fixtures import builders

    doc, blob = _strip()
    first = len(doc["accessors"])
    doc["accessors"] += [{"componentType": 5126, "count": 1_000_000, "type": "VEC3"} for _ in range(1000)]
    doc["meshes"].append({"primitives": [{"attributes": {"POSITION": first + i}} for i in range(1000)]})
    builders.save_dict(doc, blob, folder, "zero_accessors", "glb")

    doc, blob = _strip()
    first = len(doc["accessors"])
    doc["accessors"].append({"componentType": 5126, "count": 100_000, "type": "VEC3"})
    doc["meshes"].append(
        {
            "primitives": [
                {"attributes": {"POSITION": first}, "targets": [{"POSITION": first, "NORMAL": first}] * 10_000}
            ]
        }
    )
    builders.save_dict(doc, blob, folder, "shared_morphs", "glb")

    doc, blob = _strip()
    png = iio.imwrite(
        "<bytes>",
        np.random.default_rng(0).integers(0, 256, (sides["image"], sides["image"], 3), np.uint8),
        extension=".png",
    )
    doc["bufferViews"].append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(png)})
    doc["buffers"][0]["byteLength"] = len(blob) + len(png)
    doc["images"] = [{"bufferView": len(doc["bufferViews"]) - 1}] * 1000
    builders.save_dict(doc, blob + png, folder, "one_image_1000_times", "glb")

    doc, blob = _strip()
    keys = np.arange(200_000, dtype=np.float32) / 1000
    values = np.zeros((200_000, 3), np.float32)
    extra = keys.tobytes() + values.tobytes()
    doc["bufferViews"] += [
        {"buffer": 0, "byteOffset": len(blob), "byteLength": keys.nbytes},
        {"buffer": 0, "byteOffset": len(blob) + keys.nbytes, "byteLength": values.nbytes},
    ]
    doc["buffers"][0]["byteLength"] = len(blob) + len(extra)
    views = len(doc["bufferViews"])
    doc["accessors"] += [
        {
            "bufferView": views - 2,
            "componentType": 5126,
            "count": 200_000,
            "type": "SCALAR",
            "min": [0.0],
            "max": [float(keys[-1])],
        },
        {"bufferView": views - 1, "componentType": 5126, "count": 200_000, "type": "VEC3"},
    ]
    n = len(doc["accessors"])
    doc["animations"].append(
        {
            "samplers": [{"input": n - 2, "output": n - 1}],
            "channels": [{"sampler": 0, "target": {"node": 1 + i % 2, "path": "translation"}} for i in range(1000)],
        }
    )
    builders.save_dict(doc, blob + extra, folder, "shared_sampler", "glb")

    (folder / "chain.gltf").write_text(json.dumps(builders.chain_document(sides["chain"])))

    image = np.random.default_rng(1).integers(0, 256, (sides["diff"], sides["diff"], 4), np.uint8)
    iio.imwrite(folder / "a.png", image)
    image[100:200, 100:200] = 0
    iio.imwrite(folder / "b.png", image)
    return {
        "zero_accessors": ("1,000 zero-filled 12 MB accessors: 12 GB", "max_vertex_bytes 4 GiB (refused)"),
        "shared_morphs": ("10,000 targets x 100k vertices, one accessor: 24 GB", "max_morph_bytes 2 GiB (refused)"),
        "one_image_1000_times": ("a 2048^2 image listed 1,000 times: 16 GB", "decoded once: 16 MB"),
        "shared_sampler": ("1,000 channels on one 200k-key sampler: 6.4 GB", "keys decoded once: 6.4 MB"),
        "chain_pose_chunk": ("64 frames x 100k nodes posed at once: ~3.3 GB", "max_pose_bytes 256 MiB"),
        "diff_4096": ("diff of two 4096^2 RGBA PNGs at ~160 B/px: 2.7 GB", "uint8 images + tiles: ~140 MB"),
    }


def run_case(name: str, folder: Path) -> None:
    from skinrender.errors import SkinrenderError
    from skinrender.gltf import Limits, load_asset

    outcome = "loaded"
    try:
        if name == "chain_pose_chunk":
            from skinrender.anim.hierarchy import local_to_model
            from skinrender.anim.sample import rest_pose
            from skinrender.limits import chunk_frames

            asset = load_asset(folder / "chain.gltf")
            frames = chunk_frames(asset.nodes.count, Limits().max_pose_bytes)
            local_to_model(asset.nodes, rest_pose(asset.nodes, frames))
            outcome = f"posed {frames} frames a chunk"
        elif name == "diff_4096":
            from skinrender.golden import compare_paths

            outcome = "passed" if compare_paths(folder / "a.png", folder / "b.png").passed else "compared: differs"
        else:
            load_asset(folder / f"{name}.glb")
    except SkinrenderError as exc:
        outcome = f"refused: {type(exc).__name__}"
    print(json.dumps({"peak": peak_mb(), "outcome": outcome}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--smoke", action="store_true", help="small inputs: checks that the benchmark runs")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        cases = make_cases(folder, SMOKE if args.smoke else SIDES)

        def measure(case: str) -> dict:
            command = [sys.executable, __file__, case, str(folder)]
            out = subprocess.run(command, capture_output=True, text=True, check=True)
            return json.loads(out.stdout.strip().splitlines()[-1])

        base = measure("baseline")["peak"]
        print(f"baseline (import skinrender): {base:.0f} MB\n")
        print("| case | asked for before | bound | outcome | peak above baseline MB |")
        print("|---|---|---|---|---:|")
        for case, (before, bound) in cases.items():
            result = measure(case)
            print(f"| {case} | {before} | {bound} | {result['outcome']} | {result['peak'] - base:.0f} |", flush=True)


if __name__ == "__main__":
    if len(sys.argv) == 3 and not sys.argv[1].startswith("-"):  # a case, in its own process (measure)
        if sys.argv[1] == "baseline":
            import skinrender.gltf
            import skinrender.golden  # noqa: F401

            print(json.dumps({"peak": peak_mb(), "outcome": "-"}))
        else:
            run_case(sys.argv[1], Path(sys.argv[2]))
    else:
        main()
