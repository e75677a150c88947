"""--first-number N numbers image-sequence files from N (frame i is written as N + i), and
everything that reads the names back agrees: resuming, refusing, locks, batch chunks, the dry run
and EXR headers. Videos refuse it. A fake GL device keeps this fast."""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
from pathlib import Path
from types import SimpleNamespace

import pytest

import skinrender.renderer
from skinrender.batch.chunks import plan_work
from skinrender.batch.manifest import load_manifest
from skinrender.batch.session import WorkerSession
from skinrender.cli import main, render
from skinrender.cli.options import given_options
from skinrender.errors import OptionError, OutputBusyError, OutputExistsError
from skinrender.job import RenderJob
from skinrender.output.lock import OutputLock
from skinrender.output.targets import parse_target, plan_outputs
from skinrender.review import batch_items
from tests.fixtures import builders
from tests.unit.test_cli_run import SMALL, FakeRenderDevice

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(autouse=True)
def fake_gl(monkeypatch):
    monkeypatch.setattr(skinrender.renderer, "RenderDevice", FakeRenderDevice)


def names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# -- names ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("out", "frame_0", "frame_7", "from_zero"),
    [
        ("shot/####.exr", "shot/1001.exr", "shot/1008.exr", "shot/0007.exr"),
        ("shot/%06d.png", "shot/001001.png", "shot/001008.png", "shot/000007.png"),
        ("shot/f_%d.png", "shot/f_1001.png", "shot/f_1008.png", "shot/f_7.png"),
        ("shot/##.png", "shot/1001.png", "shot/1008.png", "shot/07.png"),  # wider than the padding: all digits
        ("shot/", "shot/frame_1001.png", "shot/frame_1008.png", "shot/frame_0007.png"),
        ("shot/beauty.exr", "shot/beauty_1001.exr", "shot/beauty_1008.exr", "shot/beauty_0007.exr"),
    ],
)
def test_frame_i_is_written_as_first_number_plus_i(out, frame_0, frame_7, from_zero):
    target = parse_target(out, first_number=1001)
    assert (target.frame_path(0), target.frame_path(7)) == (frame_0, frame_7)
    assert parse_target(out).frame_path(7) == from_zero  # without it, as before


def test_one_image_keeps_its_exact_name():
    assert parse_target("still.png", frame_count=1, first_number=1001).frame_path(0) == "still.png"


def test_a_video_refuses_a_first_number_but_takes_zero():
    with pytest.raises(OptionError) as caught:
        parse_target("walk.mp4", first_number=1001)
    assert caught.value.spelled("flag").startswith("--first-number 1001: applies only to image sequences")
    assert parse_target("walk.mp4", first_number=0).kind == "video"


# Fewer files than frames (their names are parsed back into frames), and more (frames looked up).
@pytest.mark.parametrize(("count", "others"), [(100, 0), (4, 50)])
def test_existing_frames_are_found_by_their_numbered_names(tmp_path, count, others):
    target = parse_target(str(tmp_path / "####.png"), first_number=1001)
    whole = (ROOT / "docs" / "dancer.png").read_bytes()
    for number in (1001, 1003):  # frames 0 and 2
        (tmp_path / f"{number}.png").write_bytes(whole)
    for other in range(others):  # files 0000-0049: an unshifted run's, not frames of this one
        (tmp_path / f"{other:04d}.png").write_bytes(whole)
    frames = range(count)
    first = re.escape(f"2 of {count} output files exist (first: {tmp_path / '1001.png'})")
    with pytest.raises(OutputExistsError, match=first):
        plan_outputs(target, frames, "refuse")
    assert list(plan_outputs(target, frames, "skip")) == [1, *range(3, count)]


def test_locks_cover_the_files_on_disk_whatever_the_numbering(tmp_path):
    shifted = parse_target(str(tmp_path / "####.png"), first_number=1001)
    with OutputLock(shifted, (0, 9)):  # files 1001-1010
        with OutputLock(parse_target(str(tmp_path / "####.png")), (0, 9)):  # files 0000-0009: disjoint
            pass
        with pytest.raises(OutputBusyError, match="frames 1001-1010 of this output"):
            OutputLock(parse_target(str(tmp_path / "%04d.png")), (1005, 1020))  # the same files 1005-1010


# -- the render command ----------------------------------------------------------------------------


def _render(strip, out, *more):
    return main([strip, *SMALL, "--frames", "3", "--first-number", "1001", "--out", str(out), *more])


def test_a_render_writes_exactly_the_numbered_files(strip, tmp_path, capsys):
    assert _render(strip, tmp_path / "shot" / "####.png", "--report", str(tmp_path / "r.json")) == 0
    assert names(tmp_path / "shot") == ["1001.png", "1002.png", "1003.png"]
    assert json.loads((tmp_path / "r.json").read_text())["frames"] == 3
    assert capsys.readouterr().err.rstrip().endswith(f"-> {tmp_path / 'shot' / '####.png'}")


def test_frame_range_still_counts_from_zero(strip, tmp_path):
    assert _render(strip, tmp_path / "shot" / "####.png", "--frame-range", "1-2") == 0
    assert names(tmp_path / "shot") == ["1002.png", "1003.png"]


def test_a_resumed_run_renders_only_its_missing_frames(strip, tmp_path, capsys):
    shot = tmp_path / "shot"
    assert _render(strip, shot / "####.png") == 0
    (shot / "1002.png").unlink()
    kept = {name: (shot / name).stat().st_mtime_ns for name in ("1001.png", "1003.png")}
    capsys.readouterr()
    assert _render(strip, shot / "####.png", "--skip-existing", "--report", str(tmp_path / "r.json")) == 0
    assert names(shot) == ["1001.png", "1002.png", "1003.png"]
    assert {name: (shot / name).stat().st_mtime_ns for name in kept} == kept
    report = json.loads((tmp_path / "r.json").read_text())
    assert (report["frames"], report["skipped"]) == (1, 2)


def test_a_run_into_numbered_files_is_refused_naming_the_first_one(strip, tmp_path, capsys):
    assert _render(strip, tmp_path / "####.png") == 0
    capsys.readouterr()
    assert _render(strip, tmp_path / "####.png") == 2
    assert f"first: {tmp_path / '1001.png'}" in capsys.readouterr().err


def test_exr_headers_carry_the_number_on_disk(strip, tmp_path):
    import OpenEXR

    assert _render(strip, tmp_path / "####.exr") == 0
    assert names(tmp_path) == ["1001.exr", "1002.exr", "1003.exr", "strip.glb"]
    header = OpenEXR.File(str(tmp_path / "1002.exr")).header()
    assert (header["frame"], header["frameTime"]) == (1002, 0.25)  # frame 1 of the render, at 1 / 4 fps


def test_the_dry_run_names_the_real_first_and_last_files(strip, tmp_path, capsys):
    assert _render(strip, tmp_path / "shot" / "####.png", "--dry-run", "--frame-range", "1-2") == 0
    assert "(1002.png .. 1003.png)" in capsys.readouterr().out
    assert not (tmp_path / "shot").exists()


@pytest.mark.parametrize(
    ("value", "out", "message"),
    [
        ("1001", "walk.mp4", "--first-number 1001: applies only to image sequences"),
        ("-1", "shot/", "--first-number -1: must be"),
    ],
)
def test_a_video_or_a_negative_number_is_an_option_error(strip, tmp_path, capsys, value, out, message):
    args = [strip, *SMALL, "--frames", "3", "--first-number", value, "--out", str(tmp_path / out)]
    assert main(args) == 2
    assert message in capsys.readouterr().err
    assert names(tmp_path) == ["strip.glb"]


def test_the_readme_examples_name_the_files_they_say():
    lines = [line for line in (ROOT / "README.md").read_text().splitlines() if "--first-number 1001 --out" in line]
    assert len(lines) == 2
    for line in lines:
        command, comment = re.split(r"\s{2,}# ", line)  # not the # of ####
        words = shlex.split(command)
        assert words[0] == "skinrender"
        parser = argparse.ArgumentParser()
        render.add_arguments(parser)
        job = RenderJob.from_options(given_options(parser.parse_args(words[1:])))
        ((first, last),) = job.time.frame_range
        target = parse_target(job.output.path, first_number=job.output.first_number)
        shown = re.findall(r"shot/\d+\.exr", comment)
        assert shown == [target.frame_path(first), target.frame_path(last)]
        assert shown == [f"shot/{1001 + first}.exr", f"shot/{1001 + last}.exr"]


# -- manifests and batch chunks --------------------------------------------------------------------


def _manifest(tmp_path, text):
    builders.save(builders.two_bone_strip(), tmp_path, "strip", "glb")
    (tmp_path / "batch.toml").write_text(text)
    return load_manifest(str(tmp_path / "batch.toml"))


def test_a_manifest_job_numbers_its_chunks_files_from_first_number(tmp_path):
    jobs = _manifest(
        tmp_path,
        '[defaults]\nmodel = "strip.glb"\nsize = "8x6"\nmsaa = 0\nfps = 4\nframes = 5\n'
        '[[job]]\nout = "shot/####.png"\nfirst_number = 1001\n',
    )
    assert jobs[0].render.output.first_number == 1001
    tasks, joins, known = plan_work(jobs, chunk=2, existing=None)
    assert ([t.render.time.frame_range for t in tasks], joins, known) == ([((0, 1),), ((2, 3),), ((4, 4),)], {}, {})
    with WorkerSession() as session:
        results = [session.execute(task) for task in tasks]
    assert [(r.error, r.frames) for r in results] == [(None, 2), (None, 2), (None, 1)]
    assert names(tmp_path / "shot") == [f"{n}.png" for n in range(1001, 1006)]
    report = SimpleNamespace(manifest=str(tmp_path / "batch.toml"), jobs=jobs, to_json=lambda: {"jobs": [{}]})
    (item,) = batch_items(report)  # the batch gallery finds the job's frames by their names
    assert (item.error, item.files) == (None, tuple(str(tmp_path / "shot" / f"{n}.png") for n in range(1001, 1006)))

    tasks, _, known = plan_work(jobs, chunk=2, existing=None)  # again: its files are found and refused
    assert tasks == [] and "5 of 5 output files exist (first: " in known[0].error and "1001.png" in known[0].error


def test_a_manifest_video_job_with_a_first_number_is_refused_unless_it_sets_zero(tmp_path):
    defaults = '[defaults]\nmodel = "strip.glb"\nfirst_number = 1001\n'
    with pytest.raises(OptionError, match=r"job\[1\].*first_number = 1001: applies only to image sequences"):
        _manifest(tmp_path, defaults + '[[job]]\nout = "shot/"\n[[job]]\nout = "walk.mp4"\n')
    jobs = _manifest(tmp_path, defaults + '[[job]]\nout = "shot/"\n[[job]]\nout = "walk.mp4"\nfirst_number = 0\n')
    assert [job.render.output.first_number for job in jobs] == [1001, 0]
    assert os.path.basename(parse_target(jobs[0].render.output.path, first_number=1001).frame_path(0)) == (
        "frame_1001.png"
    )
