"""Benchmark: load_asset on Draco and meshopt files against the same model uncompressed.

    python benchmarks/bench_load_compressed.py [--cli /tmp/gt/node_modules/.bin/gltf-transform] [--smoke]

Rows: the dancer and its committed variants (tests/fixtures/compressed/), CesiumMan from
../shared (skipped when absent; the Khronos Draco one is a .gltf with a JPEG beside it), and, with
``--cli``, every .glb in ../shared/models and a generated skinned grid of 250,000 vertices, each
compressed here by gltf-transform's ``draco`` and ``meshopt`` at their defaults (the grid also with
``draco --decode-speed 10``). Prints the best of several loads of each file, the ratio to the
uncompressed one, and for a Draco .glb the best time of ``DracoPy.decode`` over its primitives one
after the other (the loader decodes them on up to ``os.cpu_count()`` threads).
Target (issue 12): loading and decoding a Draco or meshopt file costs at most 2x the uncompressed file.
``--smoke``: one load of each file and a grid of 100 vertices (checks that it runs; without
``--cli`` the grid is loaded uncompressed only).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from importlib import resources
from pathlib import Path

import DracoPy
import numpy as np

from skinrender.gltf import Limits, load_asset
from skinrender.gltf.decode_draco import EXTENSION
from skinrender.gltf.document import read_document

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from fixtures import builders  # noqa: E402 (after the path): the test fixtures' Builder makes the grid

COMPRESSED = ROOT / "tests" / "fixtures" / "compressed"
SHARED = ROOT.parent / "shared"
REPEATS = 15


def best_of(paths: list[Path], repeats: int = REPEATS) -> list[float]:
    """Best load time of each file; the files take turns, so a busy moment of the machine hits all alike."""
    times = [[] for _ in paths]
    for _ in range(repeats):
        for path, kept in zip(paths, times):
            start = time.perf_counter()
            load_asset(path)
            kept.append(time.perf_counter() - start)
    return [min(t) for t in times]


def draco_decoder_time(path: Path, repeats: int = REPEATS) -> float | None:
    """Best time of DracoPy.decode over every Draco primitive of a .glb, one after the other; None if there is none."""
    doc = read_document(path, Limits())
    if doc.bin is None:
        return None
    views = [
        doc.json["bufferViews"][prim["extensions"][EXTENSION]["bufferView"]]
        for mesh in doc.json.get("meshes", [])
        for prim in mesh["primitives"]
        if EXTENSION in prim.get("extensions", {})
    ]
    streams = [doc.bin[v.get("byteOffset", 0) : v.get("byteOffset", 0) + v["byteLength"]] for v in views]
    if not streams:
        return None
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for data in streams:
            DracoPy.decode(data)
        best = min(best, time.perf_counter() - start)
    return best


def skinned_grid(side: int) -> builders.g.GLTF2:
    """A side x side vertex grid in the xy plane, skinned to 2 joints by height, with normals."""
    b = builders.Builder()
    y, x = np.mgrid[0:side, 0:side] / (side - 1)
    positions = np.stack([x.ravel() - 0.5, 2 * y.ravel(), np.zeros(side * side)], 1).astype(np.float32)
    joints = np.zeros((side * side, 4), np.uint16)
    joints[:, 1] = 1
    weights = np.zeros((side * side, 4), np.float32)
    weights[:, 1] = np.clip(positions[:, 1] - 0.5, 0, 1)
    weights[:, 0] = 1 - weights[:, 1]
    q = (np.arange(side - 1)[:, None] * side + np.arange(side - 1)[None]).ravel()
    indices = np.stack([q, q + 1, q + side + 1, q, q + side + 1, q + side], 1).ravel().astype(np.uint32)
    attrs = builders.g.Attributes(
        POSITION=b.accessor(positions, "VEC3", minmax=True),
        NORMAL=b.accessor(np.tile([0, 0, 1], (side * side, 1)), "VEC3"),
        JOINTS_0=b.accessor(joints, "VEC4", builders.U16),
        WEIGHTS_0=b.accessor(weights, "VEC4"),
    )
    b.gltf.meshes = [
        builders.g.Mesh(
            primitives=[builders.g.Primitive(attributes=attrs, indices=b.accessor(indices, "SCALAR", builders.U32))]
        )
    ]
    b.gltf.nodes = [
        builders.g.Node(name="grid", mesh=0, skin=0),
        builders.g.Node(name="root", children=[2]),
        builders.g.Node(name="tip", translation=[0.0, 1.0, 0.0]),
    ]
    b.gltf.scenes = [builders.g.Scene(nodes=[0, 1])]
    b.gltf.skins = [
        builders.g.Skin(joints=[1, 2], inverseBindMatrices=b.accessor(builders.STRIP_IBM.transpose(0, 2, 1), "MAT4"))
    ]
    return b.finish()


def compressed(cli: str, source: Path, folder: Path, commands: dict[str, list[str]]) -> list[tuple[str, Path]]:
    """``source`` compressed by each gltf-transform command line (label -> arguments) into ``folder``."""
    out = []
    for label, command in commands.items():
        target = folder / f"{source.stem}_{label.replace(' ', '_')}.glb"
        subprocess.run([cli, *command, str(source), str(target)], check=True, capture_output=True)
        out.append((label, target))
    return out


DEFAULTS = {"draco": ["draco"], "meshopt": ["meshopt"]}


def rows(cli: str | None, folder: Path, smoke: bool) -> list[tuple[str, Path, list[tuple[str, Path]]]]:
    out = [
        (
            "dancer",
            Path(str(resources.files("skinrender") / "data" / "dancer.glb")),
            [("draco", COMPRESSED / "dancer_draco.glb"), ("meshopt", COMPRESSED / "dancer_meshopt.glb")],
        )
    ]
    cesium_draco = SHARED / "khronos" / "CesiumMan-Draco" / "CesiumMan.gltf"
    for model in sorted((SHARED / "models").glob("*.glb")):
        variants = compressed(cli, model, folder, DEFAULTS) if cli else []
        if model.name == "CesiumMan.glb" and cesium_draco.is_file():
            variants.insert(0, ("draco (Khronos .gltf + .bin + JPEG)", cesium_draco))
        if variants:
            out.append((model.stem, model, variants))
    if cli or smoke:  # --smoke without --cli: a small grid, loaded uncompressed only
        side = 10 if smoke else 500
        grid = builders.save(skinned_grid(side), folder, "grid")
        commands = DEFAULTS | {"draco --decode-speed 10": ["draco", "--decode-speed", "10"]}
        variants = compressed(cli, grid, folder, commands) if cli else []
        out.append((f"skinned grid {side * side:,} vertices", grid, variants))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cli", help="the gltf-transform executable, to compress the models and the grid")
    parser.add_argument("--smoke", action="store_true", help="one load of each file: checks that the benchmark runs")
    args = parser.parse_args()
    repeats = 1 if args.smoke else REPEATS
    print(f"| model | file | bytes | load ms (best of {repeats}) | x uncompressed | DracoPy.decode ms |")
    print("|---|---|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for name, plain, variants in rows(args.cli, Path(tmp), args.smoke):
            base, *others = best_of([plain] + [path for _, path in variants], repeats)
            print(f"| {name} | uncompressed | {plain.stat().st_size:,} | {1000 * base:.1f} | 1.00 |  |")
            for (label, path), t in zip(variants, others):
                decoder = draco_decoder_time(path, repeats)
                cell = "" if decoder is None else f"{1000 * decoder:.1f}"
                print(f"| {name} | {label} | {path.stat().st_size:,} | {1000 * t:.1f} | {t / base:.2f} | {cell} |")


if __name__ == "__main__":
    main()
