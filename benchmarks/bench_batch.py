"""Batch benchmark: one `skinrender batch` with 2 workers vs 20 separate `skinrender` commands.

    python benchmarks/bench_batch.py [--models 20] [--frames 24] [--workers 2] [--smoke]

The models are generated copies of the two-bone strip fixture (tests/fixtures/builders.py), one
file each, so every job really loads its own model. Each job renders a 64x64 PNG sequence without
MSAA: jobs this small are dominated by process start, imports, GL context creation and model
loading, which is what a batch worker pays once instead of per job. Prints both wall times; the
outputs of the two runs are checked to be identical. ``--smoke``: 2 models of 2 frames (checks that it runs).
"""

from __future__ import annotations

import argparse
import filecmp
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from fixtures.builders import save, two_bone_strip  # noqa: E402

FLAGS = ["--size", "64x64", "--msaa", "0", "--fps", "24"]
DEFAULTS = '[defaults]\nsize = "64x64"\nmsaa = 0\nfps = 24\n'  # the same options, as a manifest


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", type=int, default=20)
    parser.add_argument("--frames", type=int, default=24)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--smoke", action="store_true", help="2 models of 2 frames: checks that the benchmark runs")
    args = parser.parse_args()
    if args.smoke:
        args.models, args.frames = 2, 2
    with tempfile.TemporaryDirectory(prefix="bench_batch_") as tmp:
        folder = Path(tmp)
        (folder / "models").mkdir()
        for i in range(args.models):
            save(two_bone_strip(), folder / "models", f"strip{i:02d}")
        manifest = folder / "batch.toml"
        manifest.write_text(
            f'{DEFAULTS}frames = {args.frames}\n\n[[job]]\nmodel = "models/*.glb"\nout = "batch/{{model}}/"\n'
        )

        started = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "skinrender", "batch", str(manifest), "--workers", str(args.workers), "--quiet"],
            check=True,
        )
        batch_seconds = time.perf_counter() - started

        started = time.perf_counter()
        for model in sorted((folder / "models").glob("*.glb")):
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "skinrender",
                    str(model),
                    *FLAGS,
                    "--frames",
                    str(args.frames),
                    "--out",
                    str(folder / "single" / model.stem) + "/",
                    "--quiet",
                ],
                check=True,
            )
        single_seconds = time.perf_counter() - started

        for model in sorted((folder / "models").glob("*.glb")):
            a, b = folder / "batch" / model.stem, folder / "single" / model.stem
            names = sorted(os.listdir(a))
            if names != sorted(os.listdir(b)) or filecmp.cmpfiles(a, b, names, shallow=False)[1:] != ([], []):
                raise SystemExit(f"outputs differ for {model.name}")
    jobs, frames = args.models, args.models * args.frames
    print(f"{jobs} jobs x {args.frames} frames (64x64, msaa 0), outputs identical")
    batch_rate = frames / batch_seconds
    print(f"skinrender batch --workers {args.workers}: {batch_seconds:6.2f} s  ({batch_rate:6.1f} frames/s)")
    print(f"{jobs} separate skinrender commands: {single_seconds:6.2f} s  ({frames / single_seconds:6.1f} frames/s)")
    print(f"speed-up: {single_seconds / batch_seconds:.2f}x")


if __name__ == "__main__":
    main()
