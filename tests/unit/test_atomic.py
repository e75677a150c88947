"""Writes never go through planted links, never replace what they must not, and leave no temporaries."""

from __future__ import annotations

import os

import numpy as np
import pytest

from skinrender.atomic import (
    TemporaryOutput,
    host_tag,
    is_temporary_name,
    remove_stale_temporaries,
    write_file,
    write_json,
)
from skinrender.errors import OutputError, OutputExistsError
from skinrender.golden import write_png
from skinrender.job import OutputSpec
from skinrender.output import open_writer, parse_target
from skinrender.posefile import write_pose


def _plant_links(folder, victim, names):
    for name in names:
        os.symlink(victim, folder / name)


def test_the_temporary_is_created_exclusively_with_an_unpredictable_name(tmp_path):
    a, b = TemporaryOutput(tmp_path / "x.png"), TemporaryOutput(tmp_path / "x.png")
    try:
        assert a.temporary != b.temporary
        assert is_temporary_name(os.path.basename(a.temporary))
        assert f"{host_tag()}-{os.getpid()}." in a.temporary
        assert os.path.dirname(a.temporary) == str(tmp_path)  # beside the target: the rename stays atomic
    finally:
        a.discard()
        b.discard()
    assert os.listdir(tmp_path) == []


def test_the_old_predictable_names_planted_as_links_are_never_written_through(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_bytes(b"precious")
    out = tmp_path / "out"
    out.mkdir()
    # every name the old recipes used: .NAME.PID.part, NAME.tmp-PID
    _plant_links(
        out,
        victim,
        [f".frame_0000.png.{os.getpid()}.part", f"pose.npz.tmp-{os.getpid()}", f".clip.mp4.{os.getpid()}.part"],
    )
    target = parse_target(str(out) + "/")
    with open_writer(target, fps=30, width=4, height=2, alpha=True, spec=OutputSpec(path=target.path)) as writer:
        writer.write(0, np.full((2, 4, 4), 7, np.uint8))
    write_pose(str(out / "pose.npz"), {"nodes/node0": np.eye(4)}, {"t": 0}, overwrite=False)
    assert victim.read_bytes() == b"precious"
    assert not os.path.islink(out / "frame_0000.png") and os.path.getsize(out / "frame_0000.png") > 0


def test_refuse_never_replaces_anything_even_a_dangling_link(tmp_path):
    os.symlink(tmp_path / "nowhere", tmp_path / "report.json")
    with pytest.raises(OutputExistsError, match="report.json exists; use --overwrite"):
        write_json(tmp_path / "report.json", {"a": 1})
    assert os.path.islink(tmp_path / "report.json") and not (tmp_path / "nowhere").exists()
    assert sorted(os.listdir(tmp_path)) == ["report.json"]  # no temporary left


def test_a_file_appearing_while_writing_is_refused_not_replaced(tmp_path):
    tmp = TemporaryOutput(tmp_path / "a.json", existing="refuse")
    tmp.file.write(b"mine")
    (tmp_path / "a.json").write_bytes(b"theirs")  # a concurrent writer got there first
    with pytest.raises(OutputExistsError, match="appeared while this run was writing it"):
        tmp.commit()
    assert (tmp_path / "a.json").read_bytes() == b"theirs"
    assert os.listdir(tmp_path) == ["a.json"]


def test_overwrite_replaces_a_link_itself_never_the_file_it_points_to(tmp_path):
    victim = tmp_path / "victim.glb"
    victim.write_bytes(b"model")
    os.symlink(victim, tmp_path / "diff.png")
    write_png(tmp_path / "diff.png", np.zeros((2, 2, 3), np.uint8), existing="overwrite")
    assert victim.read_bytes() == b"model"
    assert not os.path.islink(tmp_path / "diff.png")
    assert (tmp_path / "diff.png").read_bytes()[:4] == b"\x89PNG"


def test_diff_outputs_refuse_to_replace_a_golden_image_by_default(tmp_path):
    golden = tmp_path / "golden.png"
    golden.write_bytes(b"golden")
    with pytest.raises(OutputExistsError):
        write_png(golden, np.zeros((2, 2, 3), np.uint8))
    with pytest.raises(OutputExistsError):
        write_json(golden, {})
    assert golden.read_bytes() == b"golden"


def test_skip_keeps_an_existing_file_and_reports_it(tmp_path):
    (tmp_path / "a").write_bytes(b"old")
    assert write_file(tmp_path / "a", b"new", existing="skip") is False
    assert write_file(tmp_path / "b", b"new", existing="skip") is True
    assert (tmp_path / "a").read_bytes() == b"old" and (tmp_path / "b").read_bytes() == b"new"


def test_an_interrupted_write_leaves_nothing(tmp_path):
    with pytest.raises(KeyboardInterrupt), TemporaryOutput(tmp_path / "x.bin") as tmp:
        tmp.file.write(b"half")
        raise KeyboardInterrupt
    assert os.listdir(tmp_path) == []


def test_a_missing_folder_is_an_output_error(tmp_path):
    with pytest.raises(OutputError, match="does not exist"):
        write_file(tmp_path / "no" / "x.json", b"{}")


def test_stale_temporaries_of_dead_processes_are_removed_and_live_ones_kept(tmp_path):
    dead = 2**22 + 12345  # above the default pid_max: no such process
    stale = tmp_path / f".frame_0001.png.{host_tag()}-{dead}.0123456789abcdef.part"
    stale.write_bytes(b"x")
    elsewhere = tmp_path / f".frame_0003.png.{'0' * 8}-{dead}.0123456789abcdef.part"  # another host's writer
    elsewhere.write_bytes(b"x")
    live = TemporaryOutput(tmp_path / "frame_0002.png")
    (tmp_path / ".notes.part").write_bytes(b"not ours")
    assert remove_stale_temporaries(str(tmp_path)) == [stale.name]
    assert sorted(os.listdir(tmp_path)) == sorted([".notes.part", elsewhere.name, os.path.basename(live.temporary)])
    live.discard()


def test_a_folder_in_the_way_of_a_frame_is_named_as_such(tmp_path):
    (tmp_path / "frame_0000.png").mkdir()
    target = parse_target(str(tmp_path) + "/")
    spec = OutputSpec(path=target.path, existing="overwrite")
    with pytest.raises(OutputError, match=r"cannot write .*frame_0000\.png: a folder of that name is in the way"):
        with open_writer(target, fps=30, width=4, height=2, alpha=True, spec=spec, frames=(0, 0)) as writer:
            writer.write(0, np.zeros((2, 4, 4), np.uint8))


def test_ffmpeg_writes_through_its_descriptor_never_a_planted_name(tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    victim = tmp_path / "victim.txt"
    victim.write_bytes(b"precious")
    os.symlink(victim, tmp_path / f".clip.mp4.{os.getpid()}.part")  # the old predictable temporary
    target = parse_target(str(tmp_path / "clip.mp4"))
    with open_writer(target, fps=10, width=16, height=16, alpha=False, spec=OutputSpec(path=target.path)) as writer:
        for i in range(3):
            writer.write(i, np.full((16, 16, 4), 60 * i, np.uint8))
    assert victim.read_bytes() == b"precious"
    assert imageio_ffmpeg.count_frames_and_secs(str(tmp_path / "clip.mp4"))[0] == 3  # a whole, playable video
    assert sorted(os.listdir(tmp_path)) == sorted([f".clip.mp4.{os.getpid()}.part", "clip.mp4", "victim.txt"])


def test_a_temporary_never_takes_a_standard_descriptor_even_when_one_is_closed(tmp_path):
    # A library caller (not the CLI, which reopens them) may run with fd 1 closed: the temporary
    # would then be fd 1, and ffmpeg, handed it with pass_fds, would take it for its stdout.
    import subprocess
    import sys

    code = (
        "import os, sys; from skinrender.atomic import TemporaryOutput; os.close(1); "
        f"tmp = TemporaryOutput({str(tmp_path / 'out.bin')!r}); "
        "sys.stderr.write(str(tmp.fd)); tmp.discard()"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert int(result.stderr) > 2
    assert os.listdir(tmp_path) == []
