"""--out parsing into targets, and the refuse / overwrite / skip policy for existing outputs."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from skinrender.errors import OptionError, OutputError, OutputExistsError
from skinrender.job import OutputSpec
from skinrender.output import open_writer
from skinrender.output.targets import parse_target, plan_outputs


@pytest.mark.parametrize(
    ("out", "fmt", "frame_7"),
    [
        ("frames/", "png", "frames/frame_0007.png"),
        ("frames", "png", "frames/frame_0007.png"),  # no extension: a folder
        ("frames/%04d.png", "png", "frames/0007.png"),
        ("frames/shot_%06d.exr", "exr", "frames/shot_000007.exr"),
        ("frames/x_%d.png", "png", "frames/x_7.png"),
        ("frames/####.exr", "exr", "frames/0007.exr"),
        ("frames/f_##.PNG", "png", "frames/f_07.PNG"),
        ("still.png", "png", "still_0007.png"),  # several frames into a plain name: numbered beside it
        ("out/beauty.exr", "exr", "out/beauty_0007.exr"),
    ],
)
def test_image_sequences(out, fmt, frame_7):
    target = parse_target(out)
    assert (target.kind, target.format) == ("images", fmt)
    assert target.frame_path(7) == frame_7


def test_frame_numbers_wider_than_the_pattern_are_not_cut():
    assert parse_target("f/##.png").frame_path(1234) == "f/1234.png"


def test_an_existing_folder_is_a_sequence_folder(tmp_path):
    folder = tmp_path / "renders.v2"  # looks like a file with an extension, but it is a folder
    folder.mkdir()
    target = parse_target(str(folder))
    assert target.frame_path(3) == str(folder / "frame_0003.png")


@pytest.mark.parametrize("out", ["still.png", "deep/still.exr"])
def test_a_plain_image_name_is_one_image_when_one_frame_is_rendered(out):
    target = parse_target(out, frame_count=1)
    assert target.kind == "images"
    assert target.frame_path(0) == out
    assert target.frame_path(12) == out  # --frame-range 12-12 of a longer render still writes that file


def test_a_pattern_stays_a_pattern_for_one_frame():
    assert parse_target("f/%04d.png", frame_count=1).frame_path(0) == "f/0000.png"


@pytest.mark.parametrize("fmt", ["mp4", "webm", "gif", "mov"])
def test_videos(fmt):
    target = parse_target(f"out/walk.{fmt.upper()}")
    assert (target.kind, target.format, target.path) == ("video", fmt, f"out/walk.{fmt.upper()}")
    with pytest.raises(ValueError, match="video"):
        target.frame_path(0)


@pytest.mark.parametrize(
    ("out", "message"),
    [
        ("walk.avi", r"cannot write '\.avi' files; skinrender writes \.png, \.exr, \.mp4, \.webm, \.gif, \.mov"),
        ("walk.jpg", r"'\.jpg'"),
        ("f/##_%04d.png", "more than one frame number pattern"),
        ("", "--out is empty"),
    ],
)
def test_unusable_outputs_are_refused(out, message):
    with pytest.raises(OptionError, match=message):
        parse_target(out)


def _snapshot(folder):
    return sorted((p.name, p.stat().st_mtime_ns, p.stat().st_size) for p in folder.iterdir())


def test_refuse_lists_how_many_exist_and_touches_nothing(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    for i in (3, 1):
        (folder / f"frame_{i:04d}.png").write_bytes(b"old")
    before = _snapshot(folder)
    target = parse_target(str(folder) + "/")
    with pytest.raises(OutputExistsError) as info:
        plan_outputs(target, range(5), "refuse")
    message = str(info.value)
    assert "2 of 5 output files exist" in message
    assert f"first: {folder}/frame_0001.png" in message
    assert "--overwrite" in message and "--skip-existing" in message
    assert _snapshot(folder) == before


def test_refuse_without_existing_files_plans_every_frame_and_the_writer_makes_the_folder(tmp_path):
    target = parse_target(str(tmp_path / "a" / "b" / "%04d.png"))
    assert list(plan_outputs(target, [0, 1, 2], "refuse")) == [0, 1, 2]
    assert not (tmp_path / "a").exists()  # planning alone leaves no trace
    with open_writer(target, fps=30, width=4, height=2, alpha=True, spec=OutputSpec(path=target.path)) as writer:
        assert (tmp_path / "a" / "b").is_dir()
        writer.write(0, np.zeros((2, 4, 4), np.uint8))
    assert sorted(os.listdir(tmp_path / "a" / "b")) == ["0000.png"]


def _whole_exr(path) -> bytes:
    """The bytes of a whole 1-frame EXR (written by skinrender's own EXR writer at ``path``)."""
    target = parse_target(str(path), frame_count=1)
    with open_writer(target, fps=30, width=4, height=3, alpha=True, spec=OutputSpec(path=target.path)) as writer:
        writer.write(0, np.ones((3, 4, 4), np.float32))
    data = path.read_bytes()
    path.unlink()
    return data


def test_skip_drops_existing_frames_and_overwrite_keeps_all(tmp_path):
    target = parse_target(str(tmp_path / "####.exr"))
    whole = _whole_exr(tmp_path / "whole.exr")
    (tmp_path / "0011.exr").write_bytes(whole)
    (tmp_path / "0013.exr").write_bytes(whole)
    (tmp_path / "0099.exr").write_bytes(whole)  # outside this chunk: irrelevant
    chunk = range(10, 15)
    assert list(plan_outputs(target, chunk, "skip")) == [10, 12, 14]
    assert list(plan_outputs(target, chunk, "overwrite")) == [10, 11, 12, 13, 14]


def test_video_policies(tmp_path):
    target = parse_target(str(tmp_path / "walk.mp4"))
    assert list(plan_outputs(target, range(3), "refuse")) == [0, 1, 2]
    (tmp_path / "walk.mp4").write_bytes(b"old")
    with pytest.raises(OutputExistsError, match=r"walk\.mp4 exists; use --overwrite .* or --skip-existing"):
        plan_outputs(target, range(3), "refuse")
    assert list(plan_outputs(target, range(3), "skip")) == [0, 1, 2]  # "old" is no whole 3-frame video
    assert list(plan_outputs(target, range(3), "overwrite")) == [0, 1, 2]
    assert (tmp_path / "walk.mp4").read_bytes() == b"old"


def test_a_folder_that_cannot_be_created_is_an_output_error(tmp_path):
    (tmp_path / "file").write_bytes(b"")
    target = parse_target(str(tmp_path / "file" / "frames") + "/")
    spec = OutputSpec(path=target.path, existing="overwrite")
    with pytest.raises(OutputError, match="cannot create output folder"):
        open_writer(target, fps=30, width=4, height=2, alpha=True, spec=spec)


def test_output_package_imports_no_gl_and_encoders_lazily(tmp_path):
    script = (
        "import sys, numpy as np\n"
        "from skinrender.job import OutputSpec\n"
        "from skinrender.output import open_writer, parse_target\n"
        f"t = parse_target({str(tmp_path)!r} + '/')\n"
        "with open_writer(t, fps=30, width=4, height=2, alpha=True, spec=OutputSpec(path=t.path)) as w:\n"
        "    w.write(0, np.zeros((2, 4, 4), np.uint8))\n"
        "print(sorted(m for m in ('moderngl', 'OpenEXR', 'imageio_ffmpeg') if m in sys.modules))\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]"
    assert os.listdir(tmp_path) == ["frame_0000.png"]
