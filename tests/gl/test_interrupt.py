"""SIGINT / SIGTERM during a render: exit 130 promptly, leave only whole files, no temporaries."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import imageio.v3 as iio
import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image

pytestmark = pytest.mark.gl

FRAMES = 3000  # far more than renders before the signal: the run must really be cut short
EXIT_DEADLINE = 2.5  # seconds from the signal to the exit ("about 2 s")
# Large enough frames that a full run takes well over the deadline on software GL.
LONG_RENDER = ["--anim", "rumba", "--frames", str(FRAMES), "--size", "256x256", "--msaa", "0", "--quiet"]


def start(out: str, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "skinrender", *LONG_RENDER, "--out", out],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )


def wait_for(condition, process: subprocess.Popen, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if process.poll() is not None:
            pytest.fail(f"the render ended (exit {process.returncode}) before the signal: {process.stderr.read()!r}")
        if time.monotonic() > deadline:
            process.kill()
            process.wait()
            pytest.fail("no frame appeared in time")
        time.sleep(0.01)


def stop(process: subprocess.Popen, signum: int) -> tuple[int, float, str]:
    """Send ``signum``; return the exit code, the seconds it took to exit, and stderr."""
    sent = time.monotonic()
    process.send_signal(signum)
    try:
        _, err = process.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        process.kill()
        with contextlib.suppress(subprocess.TimeoutExpired):  # a worker left behind holds its pipes
            process.communicate(timeout=10)
        pytest.fail(f"still running 10 s after signal {signum}")
    return process.returncode, time.monotonic() - sent, err.decode()


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupted_png_sequence_leaves_only_whole_frames(gl_ctx, tmp_path, signum):
    out = tmp_path / "frames"
    process = start(f"{out}/", tmp_path)
    wait_for(lambda: out.is_dir() and any(p.name.startswith("frame_") for p in out.iterdir()), process)
    code, seconds, err = stop(process, signum)

    assert code == 130, err
    assert seconds < EXIT_DEADLINE
    assert "Traceback" not in err
    names = sorted(p.name for p in out.iterdir())
    assert 1 <= len(names) < FRAMES
    assert all(n.startswith("frame_") and n.endswith(".png") for n in names), names  # no .part files
    # The frames written are the first ones, in order, and each decodes whole.
    assert names == [f"frame_{i:04d}.png" for i in range(len(names))]
    for name in names:
        assert iio.imread(out / name, plugin="pillow").shape == (256, 256, 3)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupted_mp4_keeps_the_frames_rendered_so_far(gl_ctx, tmp_path, signum):
    video = tmp_path / "clip.mp4"
    process = start(str(video), tmp_path)
    # The encoder writes to a hidden temporary file until the end; once it holds data, frames are in.
    wait_for(lambda: any(p.stat().st_size > 0 for p in tmp_path.glob(".clip.mp4.*")), process)
    code, seconds, err = stop(process, signum)

    assert code == 130, err
    assert seconds < EXIT_DEADLINE
    assert sorted(os.listdir(tmp_path)) == ["clip.mp4"]  # published, no temporary left
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(video))
    assert 1 <= frames < FRAMES
    decoded = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(video), "-f", "rawvideo", "-pix_fmt", "rgb24", "-"],
        capture_output=True,
        check=True,
    ).stdout
    assert len(decoded) == frames * 256 * 256 * 3
    assert np.frombuffer(decoded, np.uint8).std() > 5  # real pictures


def test_an_interrupted_mp4_is_recognised_and_rendered_again_by_skip_existing(gl_ctx, tmp_path):
    from skinrender.output.completeness import video_frames as held_and_meant

    video = tmp_path / "clip.mp4"
    process = start(str(video), tmp_path)
    wait_for(lambda: any(p.stat().st_size > 0 for p in tmp_path.glob(".clip.mp4.*")), process)
    code, _, err = stop(process, signal.SIGTERM)
    assert code == 130, err
    held, meant = held_and_meant(str(video))
    assert 1 <= held < FRAMES and meant == FRAMES  # playable, and says it is short of its frames
    # the same job again with --skip-existing renders it again (a whole one would be skipped)
    again = subprocess.Popen(
        [sys.executable, "-m", "skinrender", *LONG_RENDER, "--out", str(video), "--skip-existing"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    wait_for(lambda: any(tmp_path.glob(".clip.mp4.*")), again)
    code, _, err = stop(again, signal.SIGTERM)
    assert code == 130 and "skipped" not in err, err


def test_an_interrupted_batch_leaves_no_temporary_files(gl_ctx, tmp_path):
    manifest = tmp_path / "jobs.toml"
    manifest.write_text(
        f'[defaults]\nsize = "256x256"\nmsaa = 0\nframes = {FRAMES}\nanim = "rumba"\n'
        '[[job]]\nout = "chunked.mp4"\n[[job]]\nout = "whole.webm"\n'
    )
    process = subprocess.Popen(
        [sys.executable, "-m", "skinrender", "batch", str(manifest), "--workers", "2", "--chunk", "500", "--quiet"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    chunks = tmp_path / ".chunked.mp4.chunks"
    wait_for(lambda: chunks.is_dir() and any(p.name.startswith("frame_") for p in chunks.iterdir()), process, 60)
    code, _, err = stop(process, signal.SIGINT)
    assert code == 130, err
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left in (["jobs.toml"], ["jobs.toml", "whole.webm"]), left  # no .part, no chunk folder


def test_a_closed_terminal_stops_a_batch_and_its_workers_as_ctrl_c_does(gl_ctx, tmp_path):
    # The terminal's SIGHUP reaches its whole process group: the batch and every worker.
    manifest = tmp_path / "jobs.toml"
    manifest.write_text(
        f'[defaults]\nsize = "256x256"\nmsaa = 0\nframes = {FRAMES}\nanim = "rumba"\n'
        '[[job]]\nout = "a/####.png"\n[[job]]\nout = "b/####.png"\n'
    )
    process = subprocess.Popen(
        [sys.executable, "-m", "skinrender", "batch", str(manifest), "--workers", "2", "--quiet"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    folders = [tmp_path / "a", tmp_path / "b"]
    wait_for(lambda: all(f.is_dir() and any(f.glob("*.png")) for f in folders), process, 60)
    os.killpg(process.pid, signal.SIGHUP)
    try:
        _, err = process.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.communicate()
        pytest.fail("still running 10 s after SIGHUP")
    assert process.returncode == 130, err.decode()
    for folder in folders:
        names = sorted(p.name for p in folder.iterdir())
        assert names == [f"{i:04d}.png" for i in range(len(names))], names  # whole frames, no temporaries
        for name in names:
            with Image.open(folder / name) as image:
                assert image.size == (256, 256)


def test_an_interrupted_batch_video_is_finished_without_its_temporary(gl_ctx, tmp_path):
    from skinrender.output.completeness import video_frames as held_and_meant

    manifest = tmp_path / "jobs.toml"
    manifest.write_text(
        f'[defaults]\nsize = "256x256"\nmsaa = 0\nframes = {FRAMES}\nanim = "rumba"\n[[job]]\nout = "whole.mp4"\n'
    )
    process = subprocess.Popen(
        [sys.executable, "-m", "skinrender", "batch", str(manifest), "--workers", "1", "--quiet"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    wait_for(lambda: any(p.stat().st_size > 0 for p in tmp_path.glob(".whole.mp4.*")), process, 60)
    code, _, err = stop(process, signal.SIGINT)
    assert code == 130, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["jobs.toml", "whole.mp4"]  # no .part left
    held, meant = held_and_meant(str(tmp_path / "whole.mp4"))
    assert 1 <= held < FRAMES and meant == FRAMES
