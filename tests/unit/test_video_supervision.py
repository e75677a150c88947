"""ffmpeg is supervised: stub encoders (``IMAGEIO_FFMPEG_EXE``) that exit 0 without writing, hang,
or die of SIGXFSZ end the render with a clear error (exit 1) in bounded time, publish nothing and
leave no process behind; SIGTERM ends a render stuck on ffmpeg within seconds; what is at a
video's or frame's name and is not a file is refused by --skip-existing, not opened.

The CLI runs in a subprocess (with the fake GL device of test_cli_run) under a timeout, so a
regression fails instead of hanging."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from skinrender.output.video import HANG_BASE_SECONDS, HANG_SECONDS_PER_MIB, INTERRUPT_GRACE_SECONDS

ROOT = Path(__file__).resolve().parents[2]
RUNNER = (
    "import sys, skinrender.renderer\n"
    "from tests.unit.test_cli_run import FakeRenderDevice\n"
    "skinrender.renderer.RenderDevice = FakeRenderDevice\n"
    "from skinrender.cli import main\n"
    "sys.exit(main(sys.argv[1:]))\n"
)
SMALL = ["--msaa", "0", "--fps", "4", "--progress", "none"]
STUBS = {
    "exits-0": "cat > /dev/null\nexit 0\n",  # takes every frame, writes nothing, says it succeeded
    "hangs": 'sleep 1000 &\necho $$ $! > "$0.pids"\nwait\n',  # never reads its input, never ends
    "xfsz": "kill -XFSZ $$\n",  # what the kernel does to a writer past `ulimit -f`
}


def _stub(tmp_path: Path, name: str) -> Path:
    """A stub ffmpeg that fails as ``name`` says when it encodes; it answers the encoder queries
    of planning (``-encoders``, ``-h encoder=``) with a failure, so nothing is checked against it."""
    path = tmp_path / f"ffmpeg-{name}"
    path.write_text('#!/bin/sh\ncase "$2" in -encoders|-h) exit 1;; esac\n' + STUBS[name])
    path.chmod(0o755)
    return path


def _start(args: list[str], cwd: Path, ffmpeg: Path | None = None) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), str(ROOT)])}
    if ffmpeg is not None:
        env["IMAGEIO_FFMPEG_EXE"] = str(ffmpeg)
    return subprocess.Popen(
        [sys.executable, "-c", RUNNER, *args],
        cwd=cwd,
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _finish(process: subprocess.Popen, timeout: float) -> tuple[int, str, float]:
    """(exit code, stderr, seconds it took) of ``process``, killed and failed past ``timeout``."""
    started = time.monotonic()
    try:
        _, err = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        process.communicate()
        pytest.fail(f"still running after {timeout} s")
    return process.returncode, err, time.monotonic() - started


def _alive(pid: int) -> bool:
    """A process that runs (a zombie waiting for a reaper counts as gone)."""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _outputs(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if not p.name.startswith(("ffmpeg-", "strip.")))


def test_an_encoder_that_exits_0_without_writing_publishes_nothing(strip, tmp_path):
    process = _start(
        [strip, *SMALL, "--size", "8x6", "--frames", "4", "--out", "clip.mp4"], tmp_path, _stub(tmp_path, "exits-0")
    )
    code, err, _ = _finish(process, 60)
    assert code == 1, err
    assert "ffmpeg reported success, but the video it made for clip.mp4 is empty; nothing was written" in err
    assert "rendered" not in err and "Traceback" not in err
    assert _outputs(tmp_path) == []  # neither the video nor a temporary


@pytest.mark.parametrize(
    ("size", "said"),
    [
        # tiny frames fit in the pipe: ffmpeg is waited for once its input closes
        ("8x6", "ffmpeg did not finish clip.mp4 within {:.0f} s of its last frame, so it was stopped"),
        # 256 KiB frames fill the pipe: the first one is never taken
        ("256x256", "ffmpeg stopped taking frames for clip.mp4: frame 0 was not accepted within {:.0f} s"),
    ],
    ids=["at-the-end", "mid-frame"],
)
def test_a_hanging_encoder_is_stopped_after_its_time(strip, tmp_path, size, said):
    stub = _stub(tmp_path, "hangs")
    process = _start([strip, *SMALL, "--size", size, "--frames", "4", "--out", "clip.mp4"], tmp_path, stub)
    code, err, seconds = _finish(process, 60)
    assert code == 1, err
    width, height = map(int, size.split("x"))
    allowed = HANG_BASE_SECONDS + HANG_SECONDS_PER_MIB * width * height * 4 * (4 if size == "8x6" else 1) / 1024**2
    assert said.format(allowed) in err
    assert allowed <= seconds < allowed + 20
    assert _outputs(tmp_path) == []
    pids = [int(pid) for pid in Path(f"{stub}.pids").read_text().split()]
    assert not [pid for pid in pids if _alive(pid)]  # the stub and its child were killed


def test_sigterm_ends_a_render_stuck_on_ffmpeg_and_takes_ffmpeg_down(strip, tmp_path):
    stub = _stub(tmp_path, "hangs")
    # 256 KiB frames: the first one already fills the pipe, so the render blocks on the write
    process = _start([strip, *SMALL, "--size", "256x256", "--frames", "100", "--out", "clip.mp4"], tmp_path, stub)
    deadline = time.monotonic() + 60
    while not Path(f"{stub}.pids").exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    time.sleep(0.5)
    assert process.poll() is None, process.communicate()
    process.send_signal(signal.SIGTERM)
    code, err, seconds = _finish(process, 30)
    assert code == 130, err
    assert seconds < INTERRUPT_GRACE_SECONDS + 3
    assert "error: interrupted after 0 of 100 frames; none was written" in err
    assert _outputs(tmp_path) == []
    pids = [int(pid) for pid in Path(f"{stub}.pids").read_text().split()]
    assert not [pid for pid in pids if _alive(pid)]


def test_an_encoder_killed_by_sigxfsz_names_the_file_size_limit(strip, tmp_path):
    process = _start(
        [strip, *SMALL, "--size", "8x6", "--frames", "4", "--out", "clip.mp4"], tmp_path, _stub(tmp_path, "xfsz")
    )
    code, err, _ = _finish(process, 60)
    assert code == 1, err
    assert "ffmpeg could not write clip.mp4: killed by SIGXFSZ: the file reached the file-size limit (ulimit -f)" in err
    assert _outputs(tmp_path) == []


@pytest.mark.parametrize("out", ["clip.mp4", "frames/0001.png"])
def test_skip_existing_refuses_a_fifo_at_an_outputs_name(strip, tmp_path, out):
    (tmp_path / "frames").mkdir()
    os.mkfifo(tmp_path / out)
    pattern = "frames/####.png" if out.startswith("frames") else out
    process = _start([strip, *SMALL, "--size", "8x6", "--frames", "4", "--out", pattern, "--skip-existing"], tmp_path)
    code, err, _ = _finish(process, 60)
    assert code == 2, err
    assert f"error: {out}: is a FIFO (named pipe), not a regular file, so --skip-existing cannot tell" in err
    assert "remove it, or replace it with --overwrite" in err
