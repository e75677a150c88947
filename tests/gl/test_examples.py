"""The examples run as written (with small sizes appended) and write what they say."""

from __future__ import annotations

import itertools
import os
import shutil
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from tests.fixtures.media import video_frames

pytestmark = pytest.mark.gl

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
MODELS = Path(__file__).resolve().parents[3] / "shared" / "models"
FAST = ["--size", "64x48", "--msaa", "0", "--fps", "4", "--quiet"]


def run_example(name: str, cwd: Path) -> subprocess.CompletedProcess:
    # The console script lives beside this interpreter; put it first so the installed one runs.
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    result = subprocess.run(
        ["bash", str(EXAMPLES / name), *FAST], cwd=cwd, env=env, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    return result


def test_every_example_is_tested():
    assert sorted(p.name for p in EXAMPLES.iterdir() if p.suffix in (".sh", ".py")) == [
        "01_weights_view.sh",
        "02_loop_exactly.sh",
        "03_switch_dances.sh",
        "04_turntable.sh",
        "05_golden_test.py",
        "06_layered_walk.sh",
        "07_retarget.sh",
    ]


def test_01_weights_view_writes_one_coloured_frame(gl_ctx, tmp_path):
    run_example("01_weights_view.sh", tmp_path)
    folder = tmp_path / "out" / "weights"
    assert sorted(p.name for p in folder.iterdir()) == ["frame_0000.png"]
    rgb = iio.imread(folder / "frame_0000.png", plugin="pillow").astype(int)
    assert rgb.shape == (48, 64, 3)
    assert ((rgb.max(axis=2) - rgb.min(axis=2)) > 60).sum() > 30  # weight colours, not grey


def test_02_loop_exactly_writes_one_loop_of_rumba(gl_ctx, tmp_path):
    run_example("02_loop_exactly.sh", tmp_path)
    names = sorted(p.name for p in (tmp_path / "out" / "rumba").iterdir())
    assert names == [f"frame_{i:04d}.png" for i in range(13)]  # round(3.2 s * 4 fps)


def test_03_switch_dances_writes_the_blended_video(gl_ctx, tmp_path):
    run_example("03_switch_dances.sh", tmp_path)
    frames = video_frames(tmp_path / "out" / "switch.mp4")
    assert frames.shape == (26, 48, 64, 3)  # round(6.6 s * 4 fps)
    # She keeps moving through both transitions: no two consecutive frames are the same. (Frames 0 and 8
    # may be: at t = 2 the rumba blend starts at weight 0, and hip-hop's 2 s loop is back at its start.)
    assert all(not np.array_equal(a, b) for a, b in itertools.pairwise(frames))


def test_04_turntable_writes_two_loops_of_flair(gl_ctx, tmp_path):
    run_example("04_turntable.sh", tmp_path)
    frames = video_frames(tmp_path / "out" / "turntable.mp4")
    assert frames.shape == (13, 48, 64, 3)  # round(2 loops * 1.6 s * 4 fps)


def test_examples_can_run_twice_in_the_same_folder(gl_ctx, tmp_path):
    # They pass --overwrite, so a second run replaces its own output instead of exiting 2.
    run_example("01_weights_view.sh", tmp_path)
    run_example("01_weights_view.sh", tmp_path)


def test_05_golden_test_passes_against_the_baseline_it_wrote(gl_ctx, pytester):
    shutil.copy(EXAMPLES / "05_golden_test.py", pytester.path / "test_golden_example.py")
    update = pytester.runpytest_subprocess("--golden-update")
    update.assert_outcomes(passed=1)
    baseline = pytester.path / "tests" / "golden" / "rumba_1s.png"
    assert iio.imread(baseline, plugin="pillow").shape[:2] == (128, 128)
    pytester.runpytest_subprocess().assert_outcomes(passed=1)
    # And it really compares: a mirrored baseline fails, with the diff pictures written.
    iio.imwrite(baseline, iio.imread(baseline, plugin="pillow")[:, ::-1])
    failed = pytester.runpytest_subprocess()
    failed.assert_outcomes(failed=1)
    failed.stdout.fnmatch_lines(["*golden 'rumba_1s' differs*"])


@pytest.mark.models
@pytest.mark.skipif(not (MODELS / "RobotExpressive.glb").is_file(), reason=f"real-world models not present at {MODELS}")
def test_06_layered_walk_renders_the_layered_robot(gl_ctx, tmp_path, monkeypatch):
    monkeypatch.setenv("SKINRENDER_MODELS", str(MODELS))
    run_example("06_layered_walk.sh", tmp_path)
    frames = video_frames(tmp_path / "out" / "layered_walk.mp4")
    assert frames.shape == (10, 48, 64, 3)  # 2.5 s at 4 fps
    assert all(not np.array_equal(a, b) for a, b in itertools.pairwise(frames))  # it moves throughout


@pytest.mark.models
@pytest.mark.skipif(
    not (MODELS / "Xbot.glb").is_file() or not (MODELS / "Michelle.glb").is_file(),
    reason=f"real-world models not present at {MODELS}",
)
def test_07_retarget_renders_xbot_dancing_the_samba(gl_ctx, tmp_path, monkeypatch):
    monkeypatch.setenv("SKINRENDER_MODELS", str(MODELS))
    run_example("07_retarget.sh", tmp_path)
    frames = video_frames(tmp_path / "out" / "xbot_samba.mp4")
    assert frames.shape == (8, 48, 64, 3)  # 2 s at 4 fps
    assert all(not np.array_equal(a, b) for a, b in itertools.pairwise(frames))  # it dances throughout
    mapped = iio.imread(tmp_path / "out" / "xbot_samba_mapped.png")
    assert mapped.shape[:2] == (48, 64) and np.ptp(mapped[..., :3]) > 50
