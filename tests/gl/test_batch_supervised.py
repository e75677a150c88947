"""A batch supervises its workers end to end: a stuck job times out and the batch goes on, a
thousand workers are lowered to what the machine and the work can use (issue 20)."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import pytest

from fixtures.builders import morph_target, save, two_bone_strip
from tests.unit.test_batch_supervision import TINY, cli, running

pytestmark = pytest.mark.gl


@pytest.fixture
def models(tmp_path: Path) -> Path:
    (tmp_path / "models").mkdir()
    save(two_bone_strip(), tmp_path / "models", "strip")
    save(morph_target(), tmp_path / "models", "quad")
    return tmp_path


def test_a_job_stuck_in_its_encoder_times_out_and_the_batch_goes_on(gl_ctx, models):
    pids = models / "ffmpeg.pids"
    fake = models / "ffmpeg"
    fake.write_text(f'#!/bin/sh\necho $$ >> "{pids}"\nexec sleep 300\n')  # reads no frame, never ends
    fake.chmod(0o755)
    (models / "batch.toml").write_text(
        TINY + '[[job]]\nmodel = "models/strip.glb"\nout = "hang.mp4"\n'
        '[[job]]\nmodel = "models/strip.glb"\nout = "frames/"\n'
    )
    try:
        # One worker: the PNG job waits in the stuck worker's group and must be handed to its replacement.
        code, err, seconds = cli(
            ["batch", "batch.toml", "--job-timeout", "3", "--workers", "1", "--report", "report.json"],
            models,
            timeout=90,
            IMAGEIO_FFMPEG_EXE=str(fake),
        )
        started = [int(line) for line in pids.read_text().split()]
        assert started and not any(running(pid) for pid in started), "the stuck encoder was left running"
    finally:
        for pid in [int(line) for line in pids.read_text().split()] if pids.exists() else []:
            if running(pid):
                os.kill(pid, signal.SIGKILL)
    assert code == 1, err
    assert "batch: 1 of 2 jobs ok, 2 frames" in err
    failed = [line for line in err.splitlines() if line.startswith("failed:")]
    assert len(failed) == 1 and "job[0]" in failed[0] and "timed out after 3 s" in failed[0]
    report = json.loads((models / "report.json").read_text())
    assert (report["jobs_ok"], report["jobs_failed"]) == (1, 1)
    stuck, png = report["jobs"]
    assert "timed out after 3 s" in stuck["error"] and stuck["attempts"] == 1  # not retried
    assert (png["error"], png["frames"]) == (None, 2)
    assert sorted(os.listdir(models / "frames")) == ["frame_0000.png", "frame_0001.png"]
    # no video, no temporary of it, no lock: only what was there and what the batch reported
    assert sorted(os.listdir(models)) == ["batch.toml", "ffmpeg", "ffmpeg.pids", "frames", "models", "report.json"]
    assert seconds < 60  # 3 s of timeout, the stop's grace, and workers starting


def test_a_thousand_workers_are_lowered_with_a_warning_and_the_batch_succeeds(gl_ctx, models):
    (models / "batch.toml").write_text(
        TINY + '[[job]]\nmodel = "models/strip.glb"\nout = "a/"\n[[job]]\nmodel = "models/quad.glb"\nout = "b/"\n'
    )
    code, err, _ = cli(["batch", "batch.toml", "--workers", "1000"], models, timeout=90)
    from skinrender.batch.run import JOB_SECONDS, PIXEL_SECONDS, WORKER_START_SECONDS

    machine = len(os.sched_getaffinity(0))
    work = 2 * (JOB_SECONDS + 2 * 64 * 64 * PIXEL_SECONDS)  # two tiny jobs: less than two forked start-ups
    assert code == 0, err
    warning = (
        f"warning: --workers 1000 lowered to 1 ({machine} core{'s' * (machine != 1)}, 2 job groups, "
        f"about {work:.1f} s of work for {WORKER_START_SECONDS['fork']:g} s of start-up per worker)"
    )
    assert err.splitlines()[0] == warning
    assert "batch: 2 of 2 jobs ok, 4 frames" in err
    assert sorted(os.listdir(models / "a")) == sorted(os.listdir(models / "b")) == ["frame_0000.png", "frame_0001.png"]
