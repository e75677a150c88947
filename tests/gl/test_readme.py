"""Every example in the README runs as written and produces what its line says.

The command lines are read out of the README itself: a new example without a check below fails
`test_every_readme_command_has_a_check`. Model names are the real-world files in ../shared/models
(the tests skip when that folder is absent); render commands get a small `--size` appended and the
README's batch manifest a small size and frame rate, so the whole README runs in well under a minute.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import OpenEXR
import pytest

from tests.fixtures.media import video_frames

pytestmark = pytest.mark.gl

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()
MODELS = ROOT.parent / "shared" / "models"
SMALL = ["--size", "64x64"]


def readme_blocks(kind: str) -> list[str]:
    return [m.group(1) for m in re.finditer(rf"```{kind}\n(.*?)```", README, re.S)]


def readme_commands() -> list[str]:
    """The `skinrender ...` lines of the usage block, comments and `[optional]` brackets removed."""
    usage = next(block for block in readme_blocks("sh") if block.lstrip().startswith("skinrender "))
    lines = [re.split(r"\s{2,}#", line)[0].strip() for line in usage.splitlines() if line.strip()]
    return [re.sub(r"\[([^\]]*)\]", r"\1", line) for line in lines]


def run(command: str, cwd: Path, extra: list[str]) -> subprocess.CompletedProcess:
    words = [os.path.join(MODELS, w) if w.endswith(".glb") and "/" not in w else w for w in shlex.split(command)]
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    return subprocess.run([*words, *extra], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def exr_frames(folder: Path) -> list[Path]:
    return sorted(folder.glob("*.exr"))


# Each README line, mapped to (extra arguments, check of what the line says it produces).
def _frames(cwd: Path, result) -> None:
    names = sorted(p.name for p in (cwd / "frames").iterdir())
    assert names[0] == "frame_0000.png" and len(names) == round(3.2 * 30)  # one loop of rumba (3.2 s)


def _walk(cwd: Path, result) -> None:
    assert len(video_frames(cwd / "walk.mp4")) == round(2 * 0.708 * 30)  # two loops of Walk (0.708 s)


def _fox(cwd: Path, result) -> None:
    assert len(video_frames(cwd / "fox.mp4")) == 8 * 30


def _spin(cwd: Path, result) -> None:
    probe = subprocess.run([_ffmpeg(), "-hide_banner", "-i", str(cwd / "spin.webm")], capture_output=True, text=True)
    assert "vp9" in probe.stderr and "alpha_mode" in probe.stderr.lower()  # transparent background kept
    assert len(video_frames(cwd / "spin.webm")) == 6 * 30  # one 6 s turn


def _soldier(cwd: Path, result) -> None:
    frames = exr_frames(cwd / "exr")
    assert len(frames) == round(0.700 * 30)
    header = OpenEXR.File(str(frames[0])).header()
    assert "worldToCamera" in header
    channels = OpenEXR.File(str(frames[0])).channels()
    assert {"RGBA", "Z"} <= set(channels) and channels["RGBA"].pixels.dtype == np.float32


def _info(cwd: Path, result) -> None:
    info = json.loads(result.stdout)
    assert [a["name"] for a in info["animations"]] == ["Survey", "Walk", "Run"] and info["gl"]["GL_RENDERER"]


def _pose(cwd: Path, result) -> None:
    with np.load(cwd / "pose.npz") as pose:
        assert any(k.startswith("positions/") for k in pose.files) and "meta" in pose.files


def _diff(cwd: Path, result) -> None:
    assert result.stdout.startswith(f"PASS: 0 of {round(3.2 * 30)} frames differ") and (cwd / "diff.png").exists()


def _batch(cwd: Path, result) -> None:
    outputs = sorted(p.name for p in (cwd / "turntables").iterdir())
    assert outputs == ["Fox_Run.mp4", "Fox_Survey.mp4", "Fox_Walk.mp4"]
    assert len(video_frames(cwd / "turntables" / "Fox_Walk.mp4")) == 8 * 5  # one 8 s turn at the 5 fps given here
    assert len(list((cwd / "dancer").glob("*.png"))) == 4 * 5


def _dry_run(cwd: Path, result) -> None:
    assert "Walk, 600 frames" in result.stdout and "frame_0599.png" in result.stdout
    assert not (cwd / "frames" / "frame_0599.png").exists()  # renders nothing


def _sheet(cwd: Path, result) -> None:
    assert (cwd / "review" / "index.html").exists() and iio.imread(cwd / "review" / "sheet.png").ndim == 3


def _ffmpeg() -> str:
    import imageio_ffmpeg

    return imageio_ffmpeg.get_ffmpeg_exe()


CHECKS = {
    "skinrender --anim rumba --out frames/": (SMALL, _frames),
    "skinrender Fox.glb --anim Walk --loops 2 --out walk.mp4": (SMALL, _walk),
    'skinrender Fox.glb --timeline "Survey@0, Walk@3+0.5, Run@6+1" --duration 8 --out fox.mp4': (SMALL, _fox),
    "skinrender Xbot.glb --anim idle --turn-seconds 6 --out spin.webm --background transparent": (SMALL, _spin),
    "skinrender Soldier.glb --anim Run --out exr/####.exr --exr-float --exr-depth --ground shadow "
    "--background transparent": (SMALL, _soldier),
    "skinrender info Fox.glb --json --gl": ([], _info),
    "skinrender pose Fox.glb --anim Walk --time 0.3 --out pose.npz --skinning gpu": ([], _pose),
    "skinrender diff golden/ frames/ --out diff.png": ([], _diff),
    "skinrender batch turntables.toml --workers 2": ([], _batch),
    "skinrender Fox.glb --anim Walk --frames 600 --dry-run": ([], _dry_run),
    "skinrender sheet renders/ --out review/": ([], _sheet),
}


def test_every_readme_command_has_a_check():
    assert readme_commands() == list(CHECKS)


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    if not MODELS.is_dir():
        pytest.skip(f"the README's models are not in {MODELS}")
    cwd = tmp_path_factory.mktemp("readme")
    characters = cwd / "characters"
    characters.mkdir()
    shutil.copy(MODELS / "Fox.glb", characters)
    manifest = next(b for b in readme_blocks("toml") if "[defaults]" in b)
    manifest = manifest.replace('size = "640x640"', 'size = "64x64"\nfps = 5')
    (cwd / "turntables.toml").write_text(manifest)
    return cwd


@pytest.mark.models
@pytest.mark.parametrize("command", list(CHECKS))
def test_readme_command(gl_ctx, workspace, command):
    extra, check = CHECKS[command]
    if command.startswith("skinrender diff"):
        shutil.copytree(workspace / "frames", workspace / "golden", dirs_exist_ok=True)
    if command.startswith("skinrender sheet"):
        (workspace / "renders").mkdir(exist_ok=True)
        for name in ("walk.mp4", "fox.mp4"):
            shutil.copy(workspace / name, workspace / "renders")
    result = run(command, workspace, extra)
    assert result.returncode == 0, result.stderr
    check(workspace, result)


@pytest.mark.models
def test_readme_python_examples(gl_ctx, pytester):
    if not MODELS.is_dir():
        pytest.skip(f"the README's models are not in {MODELS}")
    tmp_path = pytester.path  # also the working folder
    shutil.copy(MODELS / "Fox.glb", tmp_path)
    api, golden = (
        next(b for b in readme_blocks("python") if marker in b)
        for marker in ("RenderJob.from_options", "def test_walk_frame")
    )
    scope: dict = {}
    exec(compile(api, "README.md (Python API)", "exec"), scope)
    assert scope["image"].shape == (512, 512, 4) and scope["image"].dtype == np.uint8
    assert len(scope["frames"]) == 8 and all(f.shape == (128, 128, 4) for f in scope["frames"])
    assert scope["report"].frames == round(0.708 * 24000 / 1001) and (tmp_path / "walk.mp4").exists()
    assert scope["job"].timeline == "Run" and scope["asset"].clips[1].name == "Walk"

    pytester.makepyfile(test_fox=golden)
    pytester.runpytest("--golden-update").assert_outcomes(passed=1)
    pytester.runpytest().assert_outcomes(passed=1)
