"""Resuming with --skip-existing keeps only finished outputs: an interrupted video and a 0-byte or
cut-short frame are rendered again and replaced, a whole one is kept; the closing line, the
--report JSON and the interruption message count what was published. A fake GL device keeps
this fast."""

from __future__ import annotations

import json
import os

import imageio.v3 as iio
import numpy as np
import pytest

import skinrender.renderer
from skinrender.cli import main
from skinrender.errors import Interrupted
from skinrender.job import OutputSpec
from skinrender.output import open_writer, parse_target
from skinrender.output.completeness import video_frames
from skinrender.pipeline import run
from tests.unit.test_cli_run import SMALL, FakeRenderDevice
from tests.unit.test_pipeline import FakeDevice, FakeRenderer, job_for


@pytest.fixture(autouse=True)
def fake_gl(monkeypatch):
    monkeypatch.setattr(skinrender.renderer, "RenderDevice", FakeRenderDevice)


def _render(strip, out, frames, report, *more):
    return main([strip, *SMALL, "--frames", str(frames), "--out", str(out), "--report", str(report), *more])


def _interrupted_video(path, meant: int, written: int) -> None:
    """A video left by an interrupted render: ``written`` of the ``meant`` frames, playable."""
    spec = OutputSpec(path=str(path), preset="ultrafast")
    with pytest.raises(KeyboardInterrupt):
        with open_writer(parse_target(str(path)), fps=4, width=8, height=6, alpha=False, spec=spec, count=meant) as w:
            for i in range(written):
                w.write(i, np.full((6, 8, 4), 40 * i, np.uint8))
            raise KeyboardInterrupt


def test_an_interrupted_video_is_replaced_and_a_whole_one_kept(strip, tmp_path, capsys):
    video = tmp_path / "walk.mp4"
    _interrupted_video(video, meant=6, written=3)
    assert video_frames(str(video)) == (3, 6)

    assert _render(strip, video, 6, tmp_path / "a.json", "--skip-existing") == 0
    assert video_frames(str(video)) == (6, 6)  # replaced by the whole render
    err = capsys.readouterr().err
    assert "rendered 6 frames in" in err and "skipped" not in err and err.rstrip().endswith(f"-> {video}")
    report = json.loads((tmp_path / "a.json").read_text())
    assert (report["frames"], report["skipped"], report["output"]) == (6, 0, str(video))
    assert sorted(os.listdir(tmp_path)) == ["a.json", "strip.glb", "walk.mp4"]  # no temporary left

    before = (video.read_bytes(), video.stat().st_mtime_ns)
    assert _render(strip, video, 6, tmp_path / "b.json", "--skip-existing") == 0
    assert (video.read_bytes(), video.stat().st_mtime_ns) == before  # whole: kept as it was
    err = capsys.readouterr().err
    assert "rendered 0 frames in" in err and ", 6 existing skipped" in err
    report = json.loads((tmp_path / "b.json").read_text())
    assert (report["frames"], report["skipped"]) == (0, 6)


@pytest.mark.parametrize("fmt", ["png", "exr"])
def test_empty_and_cut_short_frames_are_rendered_again(strip, tmp_path, capsys, fmt):
    out = tmp_path / "frames" / f"####.{fmt}"
    assert _render(strip, out, 4, tmp_path / "a.json") == 0
    frames = [tmp_path / "frames" / f"{i:04d}.{fmt}" for i in range(4)]
    whole = [p.read_bytes() for p in frames]
    frames[1].write_bytes(b"")  # killed before anything was written
    frames[2].write_bytes(whole[2][: len(whole[2]) // 2])  # cut short
    kept = [(p.stat().st_mtime_ns, p.stat().st_ino) for p in (frames[0], frames[3])]
    capsys.readouterr()

    assert _render(strip, out, 4, tmp_path / "b.json", "--skip-existing") == 0
    # rendered again: the fake renderer's first two frames of this run (grey 10 and 20), decodable
    np.testing.assert_array_equal([_decode(frames[i], fmt)[0, 0, 0] for i in (1, 2)], [10, 20])
    assert [(p.stat().st_mtime_ns, p.stat().st_ino) for p in (frames[0], frames[3])] == kept
    err = capsys.readouterr().err
    assert "rendered 2 frames in" in err and ", 2 existing skipped" in err
    report = json.loads((tmp_path / "b.json").read_text())
    assert (report["frames"], report["skipped"]) == (2, 2)
    assert sorted(os.listdir(tmp_path / "frames")) == [p.name for p in frames]
    assert [p.read_bytes() for p in (frames[0], frames[3])] == [whole[0], whole[3]]


def _decode(path, fmt: str) -> np.ndarray:
    """The frame's pixels as 8-bit values (an EXR's linear values x 255)."""
    if fmt == "png":
        return iio.imread(path)
    import OpenEXR

    with OpenEXR.File(str(path)) as file:
        return np.rint(np.asarray(file.channels()["RGBA"].pixels, np.float32) * 255)


class InterruptedRenderer(FakeRenderer):
    """Ctrl-C after ``after`` frames."""

    after = 0

    def render_many(self, frames):
        for count, frame in enumerate(super().render_many(frames)):
            if count == self.after:
                raise KeyboardInterrupt
            yield frame


class InterruptingDevice(FakeDevice):
    def __init__(self, after):
        super().__init__([])
        self.after = after

    def renderer(self, settings):
        renderer = InterruptedRenderer(settings.width, settings.height, settings.output)
        renderer.after = self.after
        return renderer


def test_an_interruption_before_any_frame_names_no_folder(strip, tmp_path):
    with pytest.raises(Interrupted) as info:
        run(job_for(strip, tmp_path / "frames/", frames=6), device=InterruptingDevice(0))
    assert str(info.value) == "interrupted after 0 of 6 frames; none was written"
    assert not (tmp_path / "frames").exists()


def test_an_interrupted_sequence_counts_the_frames_on_disk(strip, tmp_path):
    with pytest.raises(Interrupted) as info:
        run(job_for(strip, tmp_path / "frames/", frames=6), device=InterruptingDevice(3))
    names = sorted(os.listdir(tmp_path / "frames")) if (tmp_path / "frames").exists() else []
    assert names == [f"frame_{i:04d}.png" for i in range(len(names))] and len(names) <= 3
    said = f"interrupted after {len(names)} of 6 frames"
    pattern = f"{tmp_path}/frames/frame_%04d.png"
    assert str(info.value) == (f"{said}; each is whole, as {pattern}" if names else f"{said}; none was written")


def test_an_interrupted_video_says_how_many_frames_it_holds(strip, tmp_path):
    video = tmp_path / "clip.mp4"
    with pytest.raises(Interrupted) as info:
        run(job_for(strip, video, frames=6), device=InterruptingDevice(3))
    assert video_frames(str(video)) == (3, 6)
    assert str(info.value) == (
        f"interrupted after 3 of 6 frames; {video} holds those 3 frames "
        "(an incomplete video: --skip-existing renders it again)"
    )
