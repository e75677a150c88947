"""Environment prefiltering: once per environment and process (issue 12: under 1 s for a 2k map).

    python benchmarks/bench_environment.py [--repeats 3] [--smoke]

Times, best of the repeats, wall and CPU: the built-in studio (made in numpy, then prefiltered),
a 2048x1024 equirect map already in memory (box-downsampled to 512x256, 5 GGX levels, the
irradiance cube), the same map read from an OpenEXR file first, and the BRDF table (computed once
per process).
``--smoke``: one repeat (the work per case is fixed by the prefilter's sizes; checks that it runs).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import OpenEXR

from skinrender.renderer.environment import (
    equirect_directions,
    read_environment,
    studio_environment,
)
from skinrender.renderer.prefilter import compute_brdf_lut, prefilter


def two_k_map() -> np.ndarray:
    """(1024, 2048, 3) float32: a noisy sky, a small sun of radiance 5000 and a grey ground."""
    rng = np.random.default_rng(0)
    directions = equirect_directions(1024, 2048)
    sky = np.clip(directions[..., 1:2], 0.0, 1.0) * np.array([0.4, 0.6, 1.0]) + 0.05
    sky = sky * rng.uniform(0.8, 1.2, size=sky.shape)
    sun = directions @ (np.array([0.3, 0.8, -0.5]) / np.linalg.norm([0.3, 0.8, -0.5])) > np.cos(np.radians(0.5))
    sky[sun] = 5000.0
    return sky.astype(np.float32)


def best(repeats: int, work) -> tuple[float, float]:
    """Least wall and least CPU seconds of ``work()`` over the repeats."""
    wall, cpu = float("inf"), float("inf")
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        work()
        wall, cpu = min(wall, time.perf_counter() - start), min(cpu, time.process_time() - start_cpu)
    return wall, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--smoke", action="store_true", help="one repeat: checks that the benchmark runs")
    args = parser.parse_args()
    if args.smoke:
        args.repeats = 1
    image = two_k_map()
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "sky.exr"
        header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
        OpenEXR.File(header, {"RGB": image}).write(str(path))
        cases = [
            ("studio: generate + prefilter", lambda: prefilter(studio_environment())),
            ("2k map in memory: prefilter", lambda: prefilter(image)),
            ("2k EXR file: read + prefilter", lambda: prefilter(read_environment(path))),
            ("BRDF table 64x64, 512 samples", compute_brdf_lut),
        ]
        for name, work in cases:
            wall, cpu = best(args.repeats, work)
            print(f"{name:32s} {wall * 1000:7.0f} ms wall {cpu * 1000:7.0f} ms CPU")


if __name__ == "__main__":
    main()
