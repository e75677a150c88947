"""Output names: only an image file name holds a frame pattern, ``%%`` and ``%#`` escape it, and
frames go into the folder the writer opened, whatever its name points to later."""

from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from skinrender.asset import Clip
from skinrender.batch.manifest import load_manifest
from skinrender.errors import OptionError
from skinrender.job import OutputSpec
from skinrender.output import open_writer
from skinrender.output.lock import LOCK_PREFIX
from skinrender.output.targets import parse_target


@pytest.mark.parametrize(
    ("out", "frame_7"),
    [
        ("proj#2", "proj#2/frame_0007.png"),  # a folder (no extension): '#' is just a character
        ("proj#2/", "proj#2/frame_0007.png"),
        ("proj#2/shot_####.png", "proj#2/shot_0007.png"),  # the folder's '#' is literal, the name's a pattern
        ("50%/f_%d.png", "50%/f_7.png"),
        ("frames/%04d", "frames/%04d/frame_0007.png"),  # no extension: a folder, taken literally
        ("shot_%02d/f.png", "shot_%02d/f_0007.png"),
        ("shot%#1_####.png", "shot#1_0007.png"),  # %# is a literal '#'
        ("100%%_%02d.exr", "100%_07.exr"),  # %% is a literal '%'
        ("%%d_##.png", "%d_07.png"),  # the escape is read first: '%%' then 'd', not '%' then '%d'
        ("%###.png", "#07.png"),  # '%#' then a two-digit pattern
        ("a%b_##.png", "a%b_07.png"),  # a '%' before anything else is itself
        ("take%#1.png", "take#1_0007.png"),  # no pattern left: numbered beside it
    ],
)
def test_patterns_are_read_only_in_an_image_file_name_and_escape_with_percent(out, frame_7):
    assert parse_target(out).frame_path(7) == frame_7


def test_one_image_with_a_literal_hash_in_its_name():
    assert parse_target("takes/take%#1.png", frame_count=1).frame_path(0) == "takes/take#1.png"
    assert parse_target("takes/take#1.png", frame_count=1).frame_path(0) == "takes/take01.png"  # unescaped: a pattern


@pytest.mark.parametrize("out", ["take#1.mp4", "proj#2/take#1.webm", "walk_%04d.mp4", "take%#1.mov"])
def test_a_video_name_is_always_literal(out):
    target = parse_target(out)
    assert (target.kind, target.path) == ("video", out)


def test_two_patterns_are_refused_with_the_escape_in_the_message():
    with pytest.raises(OptionError, match=r"more than one frame number pattern .*write %# or %%"):
        parse_target("shot#1_####.png")


def test_the_numbered_form_of_a_plain_name_is_shown_as_a_pattern_that_reads_back_the_same():
    target = parse_target("out/50%#1.png")
    assert target.frame_path(3) == "out/50#1_0003.png"
    assert parse_target(target.path).frame_path(3) == "out/50#1_0003.png"


def test_frames_and_a_video_are_written_under_names_with_hashes(tmp_path: Path):
    folder = tmp_path / "proj#2"
    target = parse_target(str(folder))
    with open_writer(target, fps=30, width=4, height=2, alpha=True, spec=OutputSpec(path=target.path)) as writer:
        writer.write(0, np.zeros((2, 4, 4), np.uint8))
    assert os.listdir(folder) == ["frame_0000.png"]
    pytest.importorskip("imageio_ffmpeg")
    video = parse_target(str(folder / "take#1.mp4"))
    with open_writer(video, fps=10, width=16, height=16, alpha=False, spec=OutputSpec(path=video.path)) as writer:
        writer.write(0, np.zeros((16, 16, 4), np.uint8))
    assert sorted(os.listdir(folder)) == ["frame_0000.png", "take#1.mp4"]


def test_a_manifest_in_a_folder_with_a_hash_plans_its_outputs_there(tmp_path: Path):
    folder = tmp_path / "batch#1"
    folder.mkdir()
    manifest = folder / "jobs.toml"
    manifest.write_text('[[job]]\nanim = "walk"\nout = "clips/take#1.mp4"\n\n[[job]]\nanim = "walk"\nout = "frames/"\n')
    clips = (Clip(0, "walk", (), 1.0),)

    def model(path, limits):
        return SimpleNamespace(path=path or "dancer.glb", clips=clips)

    jobs = load_manifest(str(manifest), open_model=model)
    assert [job.error for job in jobs] == [None, None]
    assert [job.render.output.path for job in jobs] == [str(folder / "clips" / "take#1.mp4"), f"{folder}/frames/"]
    assert parse_target(jobs[1].render.output.path).frame_path(0) == str(folder / "frames" / "frame_0000.png")


def test_a_folder_swapped_for_a_link_mid_run_still_receives_the_frames(tmp_path: Path):
    folder, moved, elsewhere = tmp_path / "out", tmp_path / "out.moved", tmp_path / "elsewhere"
    elsewhere.mkdir()
    target = parse_target(str(folder) + "/")
    spec = OutputSpec(path=target.path)
    with open_writer(target, fps=30, width=4, height=2, alpha=True, spec=spec, frames=(0, 1)) as writer:
        writer.write(0, np.zeros((2, 4, 4), np.uint8))
        os.rename(folder, moved)
        os.symlink(elsewhere, folder)  # someone with write access to the parent redirects the name
        writer.write(1, np.full((2, 4, 4), 9, np.uint8))
    assert os.listdir(elsewhere) == []
    frames = sorted(name for name in os.listdir(moved) if not name.startswith(LOCK_PREFIX))
    assert frames == ["frame_0000.png", "frame_0001.png"]
