"""The standard streams of the CLI: closed descriptors, a reader that left (``| head``), a broken
stderr, and names from files that hold terminal escapes. Without GL: the commands here load and
plan but do not render (tests/gl/test_streams.py renders)."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import skinrender.renderer
from skinrender.batch.manifest import load_manifest
from skinrender.batch.run import BatchReport, JobOutcome
from skinrender.batch.work import TaskResult
from skinrender.cli import main
from skinrender.errors import AnimationNotFoundError
from skinrender.golden import write_png
from skinrender.loading import load_model
from skinrender.progress import ProgressLine
from skinrender.timeline_spec import resolve_clip
from tests.fixtures import builders
from tests.unit.test_cli_run import FakeRenderDevice
from tests.unit.test_output_video import _decode as decode_video

ROOT = Path(__file__).resolve().parents[2]  # the fake-GL script imports tests/ from here
SOURCE = Path(skinrender.__file__).resolve().parents[1]  # the skinrender these tests import, run too
TIMEOUT = 60  # seconds: a regression that hangs fails instead
CLIPBOARD = "\x1b]52;c;cHduZWQ=\x07"  # OSC 52: writes the clipboard in several terminals
CLEAR = "\x1b[2J"  # clears the screen
SMALL = ["--size", "16x16", "--msaa", "0", "--fps", "4"]
FAKE_GL_MAIN = """\
import sys
import skinrender.renderer
from tests.unit.test_cli_run import FakeRenderDevice
skinrender.renderer.RenderDevice = FakeRenderDevice
from skinrender.cli import main
raise SystemExit(main(sys.argv[1:]))
"""


def run_cli(*args: str, close: int | None = None, fake_gl: bool = False, **kwargs) -> subprocess.CompletedProcess:
    """``python -m skinrender ARGS`` with descriptor ``close`` (0, 1 or 2) closed before it starts
    (as cron or a daemon starts it); stdout and stderr captured where they are not closed.
    ``fake_gl``: renders come from test_cli_run's fake device (flat frames, no GL context)."""
    command = [sys.executable, *(["-c", FAKE_GL_MAIN] if fake_gl else ["-m", "skinrender"]), *args]
    if close is not None:
        command = ["sh", "-c", f'exec "$@" {close}>&-', "sh", *command]
    env = {**os.environ, "PYTHONPATH": str(SOURCE)}
    kwargs.setdefault("stdout", subprocess.PIPE)
    kwargs.setdefault("stderr", subprocess.PIPE)
    return subprocess.run(command, env=env, cwd=ROOT, timeout=TIMEOUT, check=False, **kwargs)


def closed_pipe() -> int:
    """The write end of a pipe whose reader has already gone (``| head -0``)."""
    read, write = os.pipe()
    os.close(read)
    return write


def run_into_closed_pipe(*args: str, stream: str) -> subprocess.CompletedProcess:
    """skinrender with ``stream`` ("stdout" or "stderr") a pipe nobody reads any more."""
    write = closed_pipe()
    try:
        return run_cli(*args, **{stream: write})
    finally:
        os.close(write)


def hostile_model(folder: Path) -> str:
    """The two-bone strip with escapes in its clip, joint, mesh, skin and generator names."""
    gltf = builders.two_bone_strip()
    gltf.animations[0].name = f"bend{CLIPBOARD}"
    gltf.nodes[1].name = f"root{CLEAR}"
    gltf.nodes[2].name = f"tip{CLIPBOARD}"
    gltf.meshes[0].name = f"strip{CLEAR}"
    gltf.skins[0].name = f"rig{CLIPBOARD}"
    gltf.asset.generator = f"maker{CLEAR}"
    return str(builders.save(gltf, folder, "hostile", "glb"))


def assert_escaped(text: str, *names: str) -> None:
    """No raw ESC or BEL in ``text``, and each of ``names`` shown in its escaped form."""
    assert "\x1b" not in text and "\x07" not in text
    for name in names:
        assert name.replace("\x1b", "\\x1b").replace("\x07", "\\x07") in text


# --- closed descriptors --------------------------------------------------------------------------


@pytest.mark.parametrize("fd", [0, 1, 2], ids=["stdin", "stdout", "stderr"])
def test_a_video_render_is_whole_with_each_standard_descriptor_closed(strip, tmp_path, fd):
    # Before, the temporary video took the closed number and ffmpeg's own stdin or stdout replaced
    # it (an empty file, or ffmpeg writing into a pipe), and a closed stderr failed the progress line.
    out = tmp_path / "v.mp4"
    result = run_cli(strip, *SMALL, "--frames", "4", "--progress", "plain", "--out", str(out), close=fd, fake_gl=True)
    assert result.returncode == 0, result.stderr
    frames, _ = decode_video(out)
    assert frames.shape[0] == 4
    # the fake renderer's frames are flat greys 10, 20, 30, 40: the video holds them, in order
    assert np.allclose(frames.reshape(4, -1).mean(axis=1), [10, 20, 30, 40], atol=4)
    if fd != 2:
        assert b"rendered 4 frames" in result.stderr


def test_with_stderr_closed_a_report_on_stdout_is_pure_json(strip, tmp_path):
    # before, with no sys.stderr, the closing line went to stdout (print(file=None)) into the JSON
    result = run_cli(
        strip, *SMALL, "--frames", "2", "--out", str(tmp_path / "f/"), "--report", "-", close=2, fake_gl=True
    )
    assert result.returncode == 0
    assert json.loads(result.stdout)["frames"] == 2


# --- a reader that left, a broken stderr --------------------------------------------------------


def test_info_into_a_closed_pipe_ends_quietly_with_the_works_exit_code(strip):
    result = run_into_closed_pipe("info", strip, stream="stdout")
    assert result.returncode == 0
    assert result.stderr == b""  # no traceback, no "Exception ignored ... BrokenPipeError"


def test_help_into_a_closed_pipe_ends_quietly():
    result = run_into_closed_pipe("--help", stream="stdout")
    assert (result.returncode, result.stderr) == (0, b"")


def test_a_report_to_a_closed_pipe_ends_quietly_and_the_summary_still_goes_to_stderr(strip, tmp_path):
    result = run_into_closed_pipe(
        strip, "--frames", "3", "--out", str(tmp_path / "f/"), "--dry-run", "--report", "-", stream="stdout"
    )
    assert result.returncode == 0
    assert b"Traceback" not in result.stderr and b"Exception ignored" not in result.stderr
    assert b"3 frames" in result.stderr  # the plan's text, printed after the report


def test_a_broken_stderr_fails_nothing_and_the_report_is_whole(strip, tmp_path):
    result = run_into_closed_pipe(
        strip, "--frames", "3", "--out", str(tmp_path / "f/"), "--dry-run", "--report", "-", stream="stderr"
    )
    assert result.returncode == 0
    assert json.loads(result.stdout)["jobs"][0]["frames"] == 3


def test_diff_into_a_closed_pipe_keeps_its_verdict_as_exit_code(tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    write_png(str(a), np.zeros((4, 4, 4), np.uint8))
    write_png(str(b), np.full((4, 4, 4), 255, np.uint8))
    assert run_into_closed_pipe("diff", str(a), str(a), stream="stdout").returncode == 0
    differ = run_into_closed_pipe("diff", str(a), str(b), "--json", "-", stream="stdout")
    assert differ.returncode == 1  # the images differ: a reader that left changes nothing
    assert b"FAIL" in differ.stderr and b"Traceback" not in differ.stderr


def test_stdout_that_cannot_be_written_is_an_output_failure(strip):
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    with open("/dev/full", "w") as full:
        result = run_cli("info", strip, stdout=full)
    assert result.returncode == 1
    assert b"error: cannot write to standard output" in result.stderr
    assert b"Traceback" not in result.stderr and b"Exception ignored" not in result.stderr


# --- names with terminal escapes ------------------------------------------------------------------


def test_info_text_shows_every_name_escaped_and_json_keeps_them(tmp_path, capsys):
    model = hostile_model(tmp_path)
    assert main(["info", model]) == 0
    out = capsys.readouterr().out
    assert_escaped(out, f"bend{CLIPBOARD}", f"root{CLEAR}", f"tip{CLIPBOARD}", f"strip{CLEAR}", f"rig{CLIPBOARD}")
    assert_escaped(out, f"maker{CLEAR}")
    assert main(["info", model, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["animations"][0]["name"] == f"bend{CLIPBOARD}"  # JSON escapes by itself, names stay exact


def test_an_unknown_clip_lists_the_clips_escaped(tmp_path, capsys):
    model = hostile_model(tmp_path)
    assert main([model, "--anim", "bent", "--out", str(tmp_path / "f/"), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert_escaped(err, f"bend{CLIPBOARD}")
    lines = err.splitlines()  # the CLI escapes every message line by line: its own lines stay
    assert lines[0] == f"error: animation 'bent' not found in {model}."
    assert lines[1] == "Available animations (1):"
    with pytest.raises(AnimationNotFoundError) as caught:  # the library's message too, not only the CLI's
        resolve_clip(load_model(model).clips, "bent", model)
    assert_escaped(str(caught.value), f"bend{CLIPBOARD}")


def test_a_wrong_joint_suggests_names_escaped(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(skinrender.renderer, "RenderDevice", FakeRenderDevice)
    model = hostile_model(tmp_path)
    args = [model, "--size", "8x6", "--msaa", "0", "--frames", "1", "--shade", "weights", "--joint", "tip"]
    assert main([*args, "--out", str(tmp_path / "f/")]) == 2
    err = capsys.readouterr().err
    assert "did you mean" in err
    assert_escaped(err, f"tip{CLIPBOARD}")


def test_batch_list_and_its_errors_show_names_escaped(tmp_path, capsys):
    model = hostile_model(tmp_path)
    manifest = tmp_path / "jobs.toml"
    manifest.write_text(
        f'[[job]]\nmodel = "{Path(model).name}"\nanim = "bend\\u001b]52;c;cHduZWQ=\\u0007"\nout = "a/"\nframes = 2\n'
        f'[[job]]\nmodel = "{Path(model).name}"\nanim = "bent"\nout = "b/"\nframes = 2\n'
    )
    assert main(["batch", str(manifest), "--list"]) == 2  # the second job cannot run
    out = capsys.readouterr().out
    assert "cannot run" in out and "2 frames" in out
    assert_escaped(out, f"bend{CLIPBOARD}")


def test_progress_lines_show_job_names_escaped():
    for mode in ("plain", "bar"):
        stream = io.StringIO()
        ProgressLine(mode, stream).update(1, 1, job=f"walk{CLEAR}.mp4")
        assert_escaped(stream.getvalue().replace("\r\x1b[2K", ""), f"walk{CLEAR}.mp4")  # the bar's own redraw stays


def test_batch_failure_retry_and_warning_lines_show_names_escaped(tmp_path, capsys, monkeypatch):
    model = hostile_model(tmp_path)
    manifest = tmp_path / "jobs.toml"
    manifest.write_text(f'[[job]]\nmodel = "{Path(model).name}"\nframes = 2\nout = "out\\u001b[2J/"\n')

    def failed_batch(path, **kwargs):
        jobs = load_manifest(path)
        outcome = JobOutcome(retried_after=[f"attempt 1: joint tip{CLIPBOARD} crashed"])
        outcome.add(TaskResult(0, error=f"clip bend{CLIPBOARD}\nwent wrong", warnings=(f"mesh strip{CLEAR}",)), 2)
        return BatchReport(path, jobs, [outcome])

    monkeypatch.setattr("skinrender.batch.run_batch", failed_batch)
    assert main(["batch", str(manifest)]) == 1
    err = capsys.readouterr().err
    assert_escaped(err, f"out{CLEAR}", f"tip{CLIPBOARD}", f"bend{CLIPBOARD}", f"strip{CLEAR}")
    assert f"bend{CLIPBOARD}\nwent wrong".replace("\x1b", "\\x1b").replace("\x07", "\\x07") in err  # lines kept


def test_diff_text_shows_file_names_escaped(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    write_png(str(a / f"frame{CLEAR}.png"), np.zeros((4, 4, 4), np.uint8))
    assert main(["diff", str(a), str(b)]) == 1
    assert_escaped(capsys.readouterr().out, f"frame{CLEAR}.png: missing")
