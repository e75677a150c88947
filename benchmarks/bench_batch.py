"""Batch benchmarks: a batch against separate commands, and stills batches by worker count (issue 24).

    python benchmarks/bench_batch.py [--models 20] [--frames 24] [--workers 2] [--repeats 3] [--smoke]

1. One `skinrender batch` with 2 workers vs 20 separate `skinrender` commands. The models are
   generated copies of the two-bone strip fixture (tests/fixtures/builders.py), one file each, so
   every job really loads its own model. Each job renders a 64x64 PNG sequence without MSAA: jobs
   this small are dominated by process start, imports, GL context creation and model loading,
   which is what a batch worker pays once instead of per job. Prints both wall times; the outputs
   of the two runs are checked to be identical.
2. Stills batches, 512x512 lit PNG, one whole ``skinrender batch`` process each, with
   ``--workers 1``, ``--workers 2`` and the default: 2, 3 and 5 stills (where a second worker
   starts to pay), 12 stills of ../shared/models (one per model),
   the 10 Khronos models of ../shared/khronos, and 48 stills (the 12 models from 4 views). Best
   wall seconds of the repeats; the target is ``--workers 2`` within 5 % of ``--workers 1``
   (never slower). Without ../shared, 4 generated strips stand in.

3. ``--against REV...``: only the 12 stills, run by this tree and by each git revision's ``src``
   (``git archive``), one batch of each in turn, best and median of ``--repeats`` (the issue's
   "2x faster than before": ``--against 03df618 --repeats 8``).

``--smoke``: 2 models of 2 frames, and the stills of 2 generated strips at 64x64 (checks that it runs).
"""

from __future__ import annotations

import argparse
import filecmp
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
sys.path.insert(0, str(ROOT / "tests"))

from fixtures.builders import save, two_bone_strip  # noqa: E402

FLAGS = ["--size", "64x64", "--msaa", "0", "--fps", "24"]
DEFAULTS = '[defaults]\nsize = "64x64"\nmsaa = 0\nfps = 24\n'  # the same options, as a manifest


def stills_manifests(folder: Path, smoke: bool) -> list[tuple[str, str]]:
    """(label, manifest text) of each stills batch; generated strips without ../shared (or when ``smoke``)."""
    size = "64x64" if smoke else "512x512"
    defaults = f'[defaults]\nsize = "{size}"\nframes = 1\n'
    models, khronos = SHARED / "models", SHARED / "khronos"
    if smoke or not models.is_dir():
        (folder / "strips").mkdir(exist_ok=True)
        for i in range(2 if smoke else 4):
            save(two_bone_strip(), folder / "strips", f"strip{i}")
        return [("generated strips", f'{defaults}\n[[job]]\nmodel = "strips/*.glb"\nout = "out/{{model}}.png"\n')]
    own = [f"{models}/*.gl*", f"{models}/InterpolationTest/InterpolationTest.gltf"]  # 12 files
    twelve = "".join(f'\n[[job]]\nmodel = "{m}"\nout = "out/{{model}}.png"\n' for m in own)
    views = "".join(
        f'\n[[job]]\nmodel = "{m}"\nview = "{v}"\nout = "out/{{model}}-{v}.png"\n'
        for v in ("front", "left", "back", "three-quarter")
        for m in own
    )
    # The small batches where a second worker starts to pay (run.WORKER_START_SECONDS).
    few = ["BrainStem.glb", "CesiumMan.glb", "Fox.glb", "Michelle.glb", "Xbot.glb"]
    cases = [
        (
            f"{n} stills ({', '.join(m[:-4] for m in few[:n])})",
            defaults + "".join(f'\n[[job]]\nmodel = "{models}/{m}"\nout = "out/{{model}}.png"\n' for m in few[:n]),
        )
        for n in (2, 3, 5)
    ]
    cases.append(("12 stills of shared/models", defaults + twelve))
    if khronos.is_dir():
        ten = "".join(
            f'\n[[job]]\nmodel = "{khronos}/{m}"\nout = "out/{{model}}.png"\n' for m in ("*/*.gl*", "*/glTF/*.gl*")
        )
        cases.append(("10 Khronos models", defaults + ten))
    cases.append(("48 stills (12 models, 4 views)", defaults + views))
    return cases


def stills_table(repeats: int, smoke: bool) -> None:
    print("\n| stills batch | --workers 1 s | --workers 2 s | default s | 2 / 1 |")
    print("|---|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory(prefix="bench_stills_") as tmp:
        folder = Path(tmp)
        for label, text in stills_manifests(folder, smoke):
            manifest = folder / "stills.toml"
            manifest.write_text(text)
            command = [sys.executable, "-m", "skinrender", "batch", str(manifest), "--quiet", "--overwrite"]
            subprocess.run(command, check=True, capture_output=True)  # warm-up: bytecode and file caches
            best = {}
            for _ in range(repeats):  # interleaved, so that a change of load falls on every count alike
                for workers in ("1", "2", None):
                    started = time.perf_counter()
                    subprocess.run(
                        command + (["--workers", workers] if workers else []), check=True, capture_output=True
                    )
                    seconds = time.perf_counter() - started
                    best[workers] = min(best.get(workers, seconds), seconds)
            one, two, default = best["1"], best["2"], best[None]
            print(f"| {label} | {one:.2f} | {two:.2f} | {default:.2f} | {two / one:.2f} |", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", type=int, default=20)
    parser.add_argument("--frames", type=int, default=24)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3, help="runs of each stills batch and worker count")
    parser.add_argument("--stills-only", action="store_true", help="only the stills batches")
    parser.add_argument("--smoke", action="store_true", help="2 models of 2 frames: checks that the benchmark runs")
    parser.add_argument(
        "--against",
        metavar="REV",
        nargs="+",
        help="only the 12 stills, this tree against these git revisions (their src, interleaved)",
    )
    args = parser.parse_args()
    if args.smoke:
        args.models, args.frames, args.repeats = 2, 2, 1
    print(f"load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.against:
        stills_against(args.against, args.repeats, args.smoke)
        return
    if not args.stills_only:
        batch_against_commands(args)
    stills_table(args.repeats, args.smoke)


def stills_against(revisions: list[str], repeats: int, smoke: bool) -> None:
    """The 12-stills batch (the first of ``stills_manifests`` without ../shared) run by this tree's
    ``src`` and by each revision's (``git archive``), one run of each in turn: best and median."""
    with tempfile.TemporaryDirectory(prefix="bench_against_") as tmp:
        folder = Path(tmp)
        trees = {"this tree": ROOT / "src"}
        for revision in revisions:
            archive = subprocess.run(
                ["git", "-C", str(ROOT), "archive", revision, "src"], check=True, capture_output=True
            )
            (folder / revision).mkdir()
            subprocess.run(["tar", "-x", "-C", str(folder / revision)], input=archive.stdout, check=True)
            trees[revision] = folder / revision / "src"
        label, text = next(case for case in stills_manifests(folder, smoke) if "12 stills" in case[0] or smoke)
        manifest = folder / "stills.toml"
        manifest.write_text(text)
        seconds: dict[str, list[float]] = {name: [] for name in trees}
        for run in range(repeats + 1):  # the first round writes each tree's bytecode: not timed
            for name, src in trees.items():
                env = {**os.environ, "PYTHONPATH": str(src)}
                env.pop("PYTHONDONTWRITEBYTECODE", None)
                command = [sys.executable, "-m", "skinrender", "batch", str(manifest), "--quiet", "--overwrite"]
                started = time.perf_counter()
                subprocess.run(command, check=True, capture_output=True, env=env)
                if run:
                    seconds[name].append(time.perf_counter() - started)
    print(f"\n{label}, {repeats} interleaved runs of each tree:\n")
    print("| tree | best s | median s | best / this tree's |")
    print("|---|---:|---:|---:|")
    ours = min(seconds["this tree"])
    for name, times in seconds.items():
        print(f"| {name} | {min(times):.3f} | {statistics.median(times):.3f} | {min(times) / ours:.2f}x |")


def batch_against_commands(args: argparse.Namespace) -> None:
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
