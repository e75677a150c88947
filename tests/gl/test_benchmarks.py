"""Every benchmark runs: ``benchmarks/bench_*.py --smoke`` exits 0 and prints each of its tables.

The smoke runs take the benchmarks' own code paths at tiny sizes, so a rename in the package
breaks the test instead of a benchmark nobody runs. They work with and without ../shared (the
rows of real-world models are skipped or replaced by generated ones).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.gl

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"
SCRIPTS = sorted(BENCHMARKS.glob("bench_*.py"))

# What each benchmark's smoke run prints whatever ../shared holds: each table's header (or, for the
# tables without one, their unit) and the label of its last row.
TABLES = {
    "bench_anim.py": ("ns/(node*frame)", "generated 16 joints, 3-entry timeline"),
    "bench_batch.py": ("outputs identical", "separate skinrender commands", "speed-up:"),
    "bench_bvh.py": ("| frames | joints | file MB | parse s | parse CPU s | load s | load CPU s |", "| 1,000 | 24 |"),
    "bench_budgets.py": ("| case | asked for before | bound | outcome | peak above baseline MB |", "| diff_4096 |"),
    "bench_environment.py": ("ms wall", "BRDF table 64x64"),
    "bench_hierarchy.py": ("| depth | file MB | load s |", "| 100 |"),
    "bench_load_compressed.py": ("| model | file | bytes | load ms", "| skinned grid 100 vertices | uncompressed |"),
    "bench_materials.py": ("ms CPU/frame", "base colour and normal only"),
    "bench_raw_moderngl.py": ("no extra features", "srgb studio depth_texture pbo", "64x64 msaa 0  raw"),
    "bench_render.py": ("steady/bound", "dancer 64x64 msaa0", "peak RSS mp4 128x128: 2 frames"),
    "bench_reference.py": (
        "| case | mean ΔE2000 | p95 shift-tolerant ΔE2000 | mean ΔL* | silhouette px off (within 1 px?) |",
        "| smoke: colour offset +8 |",
        "| map | normal | E/π brute force | irradiance cube | roughness 1 brute force | chain at roughness 1 |",
        "| contrast | up |",
    ),
    "bench_renderer.py": ("ms CPU/frame", "64x64 msaa 0  unlit"),
    "bench_retarget.py": ("| case | frames | ms | x baseline |", "| the retargeted clip: sample + world matrices |"),
    "bench_startup.py": (
        "| stage | seconds (fastest timed run) |",
        "| whole process, timed |",
        "first frame of a 64x64 lit job",
        "| frames | first frame (s, median) | peak memory (MB) |",
        "1,000 vs 10 frames",
    ),
}


def test_every_benchmark_says_what_its_smoke_run_prints():
    assert sorted(TABLES) == [script.name for script in SCRIPTS]


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda script: script.name)
def test_smoke_run_exits_0_and_prints_its_tables(gl_ctx, tmp_path, script):
    result = subprocess.run(
        [sys.executable, str(script), "--smoke"], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    for text in TABLES.get(script.name, ()):
        assert text in result.stdout, f"{script.name} --smoke did not print {text!r}:\n{result.stdout}"


def test_the_batch_benchmark_runs_the_stills_against_a_revision(gl_ctx, tmp_path):
    if subprocess.run(["git", "-C", str(BENCHMARKS), "rev-parse", "HEAD"], capture_output=True).returncode:
        pytest.skip("not a git checkout: no revision to compare with")
    result = subprocess.run(
        [sys.executable, str(BENCHMARKS / "bench_batch.py"), "--smoke", "--against", "HEAD"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    rows = [
        line for line in result.stdout.splitlines() if line.startswith("| this tree |") or line.startswith("| HEAD |")
    ]
    assert len(rows) == 2, result.stdout
