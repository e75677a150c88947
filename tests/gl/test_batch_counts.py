"""A batch counts what its jobs left on disk: a job that fails half way reports the frames it
published, a chunked video whose join fails reports none (its chunk frames are not the video),
and a FIFO at one job's video name fails that job alone."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from fixtures.builders import save, two_bone_strip
from skinrender.batch import run_batch

pytestmark = pytest.mark.gl

HEAD = """
[defaults]
size = "64x64"
msaa = 0
fps = 10
frames = {frames}

[[job]]
model = "strip.glb"
out = "{out}"
"""


def manifest(folder: Path, out: str, frames: int, more: str = "") -> str:
    save(two_bone_strip(), folder, "strip")
    path = folder / "jobs.toml"
    path.write_text(HEAD.format(frames=frames, out=out) + more)
    return str(path)


def test_a_job_that_fails_half_way_counts_the_frames_it_left(gl_ctx, tmp_path):
    (tmp_path / "frames").mkdir()
    os.mkfifo(tmp_path / "frames" / "frame_0003.png")  # never replaced, even with --overwrite
    report = run_batch(manifest(tmp_path, "frames/", 6), workers=1, existing="overwrite")
    outcome = report.outcomes[0]
    assert outcome.error is not None and "FIFO" in outcome.error
    on_disk = [name for name in os.listdir(tmp_path / "frames") if name != "frame_0003.png"]
    assert len(on_disk) >= 3  # frames 0-2 are sent and published before 3 fails
    assert outcome.frames == len(on_disk)
    assert report.to_json()["jobs"][0]["outputs"] == [f"{tmp_path}/frames/"]


def test_a_chunked_video_whose_join_fails_reports_no_frames_and_no_output(gl_ctx, tmp_path, monkeypatch):
    stub = tmp_path / "ffmpeg"
    stub.write_text("#!/bin/sh\necho 'stub encoder: refusing' >&2\nexit 1\n")
    stub.chmod(0o755)
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", str(stub))
    report = run_batch(manifest(tmp_path, "clip.mp4", 4), workers=1, chunk=2)
    outcome = report.outcomes[0]
    assert outcome.error is not None and "stub encoder" in outcome.error
    assert (outcome.frames, outcome.skipped) == (0, 0)
    assert report.to_json()["jobs"][0]["outputs"] == []
    assert not (tmp_path / "clip.mp4").exists()


def test_a_fifo_at_a_chunked_videos_name_fails_that_job_alone(gl_ctx, tmp_path):
    os.mkfifo(tmp_path / "clip.mp4")
    other = '\n[[job]]\nmodel = "strip.glb"\nout = "still/"\n'
    report = run_batch(manifest(tmp_path, "clip.mp4", 4, other), workers=1, chunk=2, existing="skip")
    video, still = report.outcomes
    assert video.error is not None and "FIFO" in video.error
    assert still.error is None and still.frames == 4
    assert len(os.listdir(tmp_path / "still")) == 4
