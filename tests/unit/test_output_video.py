"""Video writers: decodable files with the exact frame count, size and rate; alpha; odd sizes;
interruption keeps a playable file; failures leave nothing behind. Tiny clips keep this fast."""

from __future__ import annotations

import errno
import os
import re
import subprocess
from fractions import Fraction

import imageio_ffmpeg
import numpy as np
import pytest

from skinrender.errors import OptionError, OutputError
from skinrender.job import OutputSpec
from skinrender.output import open_writer, parse_target, plan_outputs
from skinrender.output.completeness import video_frames, video_is_complete
from skinrender.output.video import fps_fraction

H, W = 48, 64


def _frame(i: int, height: int = H, width: int = W, alpha: int = 255) -> np.ndarray:
    """Flat colour whose red level encodes the frame number, so order and colour can be checked."""
    frame = np.empty((height, width, 4), np.uint8)
    frame[...] = (30 + 40 * i, 160, 90, alpha)
    return frame


def _encode(path, count, *, fps=25, width=W, height=H, alpha=False, alpha_value=255, **spec):
    target = parse_target(str(path))
    options = OutputSpec(path=str(path), **{"preset": "ultrafast", **spec})
    with open_writer(target, fps=fps, width=width, height=height, alpha=alpha, spec=options) as writer:
        assert writer.wants == "srgb8"
        for i in range(count):
            writer.write(i, _frame(i, height, width, alpha_value))
    return writer


def _decode(path, *, rgba=False):
    """(frames (N, H, W, C) uint8, fps) as ffmpeg decodes the file, one output frame per stored frame."""
    vp9_alpha = ["-c:v", "libvpx-vp9"] if str(path).endswith(".webm") else []  # only libvpx decodes VP9 alpha
    result = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", *vp9_alpha, "-i", str(path),
         "-fps_mode", "passthrough", "-f", "rawvideo", "-pix_fmt", "rgba" if rgba else "rgb24", "-"],
        capture_output=True, check=True,
    )  # fmt: skip
    info = result.stderr.decode()
    width, height = map(int, re.search(r"Video: .*?, (\d+)x(\d+)", info).groups())
    fps = float(re.search(r"([\d.]+) fps", info).group(1))
    return np.frombuffer(result.stdout, np.uint8).reshape(-1, height, width, 4 if rgba else 3), fps


def _packet_rate(path) -> Fraction:
    """Frame rate from the container's timestamps (time base x packet durations), exactly."""
    log = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(path), "-c", "copy", "-f", "framecrc", "-"],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    num, den = map(int, re.search(r"^#tb 0: (\d+)/(\d+)", log, re.M).groups())
    durations = {int(line.split(",")[3]) for line in log.splitlines() if line and not line.startswith("#")}
    assert len(durations) == 1, f"frame durations vary: {durations}"
    return 1 / (durations.pop() * Fraction(num, den))


@pytest.mark.parametrize("fmt", ["mp4", "webm", "gif", "mov"])
def test_video_decodes_to_the_frames_written(tmp_path, fmt):
    path = tmp_path / f"clip.{fmt}"
    writer = _encode(path, 5)
    frames, fps = _decode(path)
    assert frames.shape == (5, H, W, 3)
    assert fps == pytest.approx(25.0)
    # colours survive (BT.709 conversion tagged and decoded; GIF palette): red encodes the frame number
    expected = np.array([[30 + 40 * i, 160, 90] for i in range(5)], float)
    np.testing.assert_allclose(frames.reshape(5, -1, 3).mean(axis=1), expected, atol=4)
    assert os.listdir(tmp_path) == [f"clip.{fmt}"]  # no temporary file left
    assert writer.encode_seconds > 0


@pytest.mark.parametrize(
    ("fmt", "fps", "rate"),
    [("mp4", 23.976, Fraction(24000, 1001)), ("mov", 29.97, Fraction(30000, 1001)), ("gif", 25, Fraction(25))],
)
def test_exact_frame_rate(tmp_path, fmt, fps, rate):
    path = tmp_path / f"clip.{fmt}"
    _encode(path, 4, fps=fps)
    assert _packet_rate(path) == rate


def test_fps_fraction():
    assert fps_fraction(23.976) == Fraction(24000, 1001)
    assert fps_fraction(59.94) == Fraction(60000, 1001)
    assert fps_fraction(30) == 30
    assert fps_fraction(12.5) == Fraction(25, 2)
    assert fps_fraction(Fraction(24000, 1001)) == Fraction(24000, 1001)
    for bad in (0, -24, float("nan"), float("inf")):
        with pytest.raises(OptionError, match="--fps"):
            fps_fraction(bad)


@pytest.mark.parametrize("fmt", ["mov", "webm"])
def test_alpha_is_kept(tmp_path, fmt):
    path = tmp_path / f"clip.{fmt}"
    _encode(path, 3, alpha=True, alpha_value=100)
    frames, _ = _decode(path, rgba=True)
    assert frames.shape == (3, H, W, 4)
    np.testing.assert_allclose(frames[..., 3], 100, atol=2)


def test_odd_size_for_mp4_is_refused_before_anything_is_written(tmp_path):
    path = tmp_path / "clip.mp4"
    with pytest.raises(OptionError) as info:
        _encode(path, 2, width=65, height=48)
    assert str(info.value) == (
        "--size 65x48: mp4 output needs even width and height (H.264 yuv420p); "
        "use --size 64x48, --pad, or write PNG frames"
    )
    assert os.listdir(tmp_path) == []


def test_odd_size_for_mp4_is_padded_on_request(tmp_path):
    path = tmp_path / "clip.mp4"
    _encode(path, 3, width=65, height=49, pad=True)
    frames, _ = _decode(path)
    assert frames.shape == (3, 50, 66, 3)


@pytest.mark.parametrize("fmt", ["webm", "gif", "mov"])
def test_odd_sizes_work_where_the_format_allows_them(tmp_path, fmt):
    path = tmp_path / f"clip.{fmt}"
    _encode(path, 2, width=65, height=49)
    assert _decode(path)[0].shape == (2, 49, 65, 3)


@pytest.mark.parametrize("fmt", ["mp4", "gif"])
def test_interrupt_keeps_a_playable_file_of_the_frames_written(tmp_path, fmt):
    path = tmp_path / f"clip.{fmt}"
    target = parse_target(str(path))
    with pytest.raises(KeyboardInterrupt):
        with open_writer(target, fps=25, width=W, height=H, alpha=False, spec=OutputSpec(path=str(path))) as writer:
            for i in range(4):
                writer.write(i, _frame(i))
            raise KeyboardInterrupt
    frames, _ = _decode(path)
    assert frames.shape[0] == 4
    assert os.listdir(tmp_path) == [f"clip.{fmt}"]


@pytest.mark.parametrize("fmt", ["mp4", "webm", "mov", "gif"])
def test_an_interrupted_video_plays_but_is_recognisably_incomplete(tmp_path, fmt):
    path = tmp_path / f"clip.{fmt}"
    target = parse_target(str(path))
    spec = OutputSpec(path=str(path), preset="ultrafast")
    with pytest.raises(KeyboardInterrupt):
        with open_writer(target, fps=25, width=W, height=H, alpha=False, spec=spec, count=9) as writer:
            for i in range(4):
                writer.write(i, _frame(i))
            raise KeyboardInterrupt
    assert _decode(path)[0].shape[0] == 4  # playable, 4 frames
    held, meant = video_frames(str(path))
    assert (held, meant) == (4, None if fmt == "gif" else 9)  # GIF has no metadata: its count decides
    assert not video_is_complete(str(path), 9)
    assert plan_outputs(target, range(9), "skip") == range(9)  # --skip-existing renders it again


@pytest.mark.parametrize("fmt", ["mp4", "webm", "mov", "gif"])
def test_a_whole_video_is_complete_and_skipped(tmp_path, fmt):
    path = tmp_path / f"clip.{fmt}"
    with open_writer(
        parse_target(str(path)),
        fps=25,
        width=W,
        height=H,
        alpha=False,
        spec=OutputSpec(path=str(path), preset="ultrafast"),
        count=5,
    ) as writer:
        for i in range(5):
            writer.write(i, _frame(i))
    assert video_frames(str(path)) == (5, None if fmt == "gif" else 5)
    assert video_is_complete(str(path), 5)
    assert not video_is_complete(str(path), 6)  # a longer render asked for now: not this video
    assert list(plan_outputs(parse_target(str(path)), range(5), "skip")) == []


def test_skip_replaces_an_incomplete_video_and_keeps_a_complete_one(tmp_path):
    # what a chunked batch's join does: its writer publishes under "skip" itself
    path = tmp_path / "clip.mp4"
    target = parse_target(str(path))
    spec = OutputSpec(path=str(path), preset="ultrafast", existing="skip")
    with pytest.raises(KeyboardInterrupt):
        with open_writer(target, fps=25, width=W, height=H, alpha=False, spec=spec, count=5) as writer:
            for i in range(2):
                writer.write(i, _frame(i))
            raise KeyboardInterrupt
    assert video_frames(str(path)) == (2, 5) and writer.published == 2
    for run in range(2):
        with open_writer(target, fps=25, width=W, height=H, alpha=False, spec=spec, count=5) as writer:
            for i in range(5):
                writer.write(i, _frame(i + run))
        if run == 0:
            assert (writer.published, writer.kept) == (5, 0)  # the incomplete one was replaced
            whole = path.read_bytes()
    assert (writer.published, writer.kept) == (0, 5)  # the complete one was kept
    assert path.read_bytes() == whole and video_frames(str(path)) == (5, 5)
    assert os.listdir(tmp_path) == ["clip.mp4"]


def test_a_file_that_is_not_a_video_holds_no_frames(tmp_path):
    (tmp_path / "clip.mp4").write_bytes(b"\x00" * 100)
    assert video_frames(str(tmp_path / "clip.mp4")) == (0, None)


def test_an_ffmpeg_failure_is_an_output_error_and_leaves_nothing(tmp_path):
    with pytest.raises(OutputError, match=r"ffmpeg could not write .*clip\.mp4:\n.*no_such_codec"):
        _encode(tmp_path / "clip.mp4", 3, codec="no_such_codec")
    assert os.listdir(tmp_path) == []


def test_disk_full_at_the_rename_is_an_output_error_and_leaves_nothing(tmp_path, monkeypatch):
    def full(src, dst):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "replace", full)  # publishing by overwrite
    monkeypatch.setattr(os, "link", lambda src, dst, **kw: full(src, dst))  # publishing by refuse
    with pytest.raises(OutputError, match=rf"^no space left writing {tmp_path}/clip\.mp4$"):
        _encode(tmp_path / "clip.mp4", 2)
    assert os.listdir(tmp_path) == []


def test_no_frames_makes_no_file(tmp_path):
    with pytest.raises(OutputError, match="no frames were written"):
        _encode(tmp_path / "clip.mp4", 0)
    assert os.listdir(tmp_path) == []


def test_frames_must_come_in_order_and_match_the_size(tmp_path):
    path = tmp_path / "clip.mp4"
    target = parse_target(str(path))
    with open_writer(target, fps=25, width=W, height=H, alpha=False, spec=OutputSpec(path=str(path))) as writer:
        writer.write(10, _frame(0))
        with pytest.raises(ValueError, match="got frame 12, expected 11"):
            writer.write(12, _frame(1))
        with pytest.raises(ValueError, match=r"expected \(48, 64, 4\) uint8"):
            writer.write(11, _frame(1, height=W, width=H))
    assert _decode(path)[0].shape[0] == 1


@pytest.mark.parametrize("fmt", ["mp4", "webm"])
def test_yuv_video_uses_and_tags_the_bt709_matrix(tmp_path, fmt):
    # Players assume BT.709 for HD; decode with that matrix forced, whatever the tags say.
    path = tmp_path / f"clip.{fmt}"
    _encode(path, 1)
    result = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(path), "-vf", "scale=in_color_matrix=bt709",
         "-f", "rawvideo", "-pix_fmt", "rgb24", "-"],
        capture_output=True, check=True,
    )  # fmt: skip
    assert re.search(r"Video: .*\(tv, bt709", result.stderr.decode())
    pixels = np.frombuffer(result.stdout, np.uint8).reshape(-1, 3).astype(float)
    np.testing.assert_allclose(pixels.mean(axis=0), [30, 160, 90], atol=3)


def test_an_interruption_while_the_writer_starts_leaves_nothing_behind(tmp_path, monkeypatch):
    # Ctrl-C (or SIGTERM) as ffmpeg starts: no ``with`` owns the writer yet, so it must undo its
    # lock and its temporary itself (a stale temporary once made the next run's start look busy).
    import skinrender.output.video as video

    popen = video.subprocess.Popen

    def interrupted(command, *args, **kwargs):
        if "rawvideo" in command:  # the writer's ffmpeg; looking ffmpeg up runs it too
            raise KeyboardInterrupt
        return popen(command, *args, **kwargs)

    monkeypatch.setattr(video.subprocess, "Popen", interrupted)
    path = tmp_path / "clip.mp4"
    with pytest.raises(KeyboardInterrupt):
        open_writer(parse_target(str(path)), fps=10, width=16, height=16, alpha=False, spec=OutputSpec(path=str(path)))
    assert os.listdir(tmp_path) == []
