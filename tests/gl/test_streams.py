"""A real render (the embedded dancer, tiny and unlit) with a standard descriptor closed, and with
its report going into a pipe whose reader has left: the video is whole and the exit code is 0."""

from __future__ import annotations

import json

import pytest

from tests.unit.test_cli_streams import run_cli, run_into_closed_pipe
from tests.unit.test_output_video import _decode as decode_video

pytestmark = pytest.mark.gl

TINY = ["--anim", "rumba", "--size", "64x64", "--frames", "4", "--shade", "unlit", "--msaa", "0"]


@pytest.mark.parametrize("fd", [0, 1, 2], ids=["stdin", "stdout", "stderr"])
def test_a_video_render_with_a_standard_descriptor_closed_writes_a_playable_video(gl_ctx, tmp_path, fd):
    out = tmp_path / "dancer.mp4"
    result = run_cli(*TINY, "--progress", "plain", "--out", str(out), close=fd)
    assert result.returncode == 0, result.stderr
    frames, _ = decode_video(out)
    assert frames.shape == (4, 64, 64, 3)
    assert frames.std() > 1  # the dancer, not an empty picture


def test_a_report_into_a_closed_pipe_loses_nothing_else(gl_ctx, tmp_path):
    out = tmp_path / "dancer.mp4"
    result = run_into_closed_pipe(*TINY, "--out", str(out), "--report", "-", stream="stdout")
    assert result.returncode == 0
    assert b"Traceback" not in result.stderr and b"Exception ignored" not in result.stderr
    assert b"rendered 4 frames" in result.stderr  # the closing line, after the report
    assert decode_video(out)[0].shape[0] == 4


def test_with_stderr_broken_the_report_on_stdout_is_whole(gl_ctx, tmp_path):
    out = tmp_path / "dancer.mp4"
    result = run_into_closed_pipe(*TINY, "--out", str(out), "--report", "-", "--progress", "plain", stream="stderr")
    assert result.returncode == 0
    assert json.loads(result.stdout)["frames"] == 4
    assert decode_video(out)[0].shape[0] == 4
