"""The pipeline without GL: a fake renderer records what it is given and returns flat images."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

import imageio.v3 as iio
import numpy as np
import pytest

from skinrender.errors import OutputExistsError
from skinrender.job import ImageSpec, OutputSpec, RenderJob, TimeSpec
from skinrender.pipeline import run
from tests.fixtures import builders


@dataclass
class FakeFrame:
    rgba: np.ndarray
    depth: np.ndarray | None = None


class FakeRenderer:
    info: ClassVar[dict] = {"backend": "fake"}

    def __init__(self, width, height, wants):
        self.width, self.height, self.wants = width, height, wants
        self.frames = []
        self.meshes = None
        self.timings = {"render": 0.0}

    def upload(self, meshes):
        self.meshes = meshes

    def render_many(self, frames):
        for frame in frames:
            self.frames.append(frame)
            value = len(self.frames) * 10
            if self.wants == "srgb8":
                yield FakeFrame(np.full((self.height, self.width, 4), value, np.uint8))
            else:
                yield FakeFrame(np.full((self.height, self.width, 4), value / 255, np.float32))


class FakeDevice:
    """pipeline.run's device: makes FakeRenderers and keeps them in ``log``."""

    def __init__(self, log):
        self.log = log

    def renderer(self, settings):
        renderer = FakeRenderer(settings.width, settings.height, settings.output)
        self.log.append(renderer)
        return renderer


class FakeRecordingDevice(FakeDevice):
    """A FakeDevice that keeps the RenderSettings it was asked for."""

    def renderer(self, settings):
        self.log.append(settings)
        return FakeRenderer(settings.width, settings.height, settings.output)


def job_for(model, out, **time):
    return RenderJob(
        model=model,
        timeline=None,
        output=OutputSpec(path=str(out)),
        time=TimeSpec(fps=4, **time),
        image=ImageSpec(width=8, height=6, msaa=0),
    )


def test_two_frame_png_sequence(strip, tmp_path):
    log = []
    report = run(job_for(strip, tmp_path / "frames/", frames=2), device=FakeDevice(log))
    assert report.frames == 2
    assert sorted(p.name for p in (tmp_path / "frames").iterdir()) == ["frame_0000.png", "frame_0001.png"]
    np.testing.assert_array_equal(iio.imread(tmp_path / "frames" / "frame_0001.png")[..., :3], 20)
    renderer = log[0]
    assert renderer.wants == "srgb8"
    assert len(renderer.meshes) == 1


def test_frames_carry_the_pose_at_their_time(strip, tmp_path):
    # fixture "bend": the root translates (0,0,0) -> (1,0,0) over 1 s; joint 0's matrix is world(root)
    log = []
    run(job_for(strip, tmp_path / "f/", frames=3), device=FakeDevice(log))
    frames = log[0].frames
    np.testing.assert_allclose([f.matrices[0][0, 3] for f in frames], [0.0, 0.25, 0.5], atol=1e-6)
    # the auto camera does not move between frames
    np.testing.assert_array_equal(frames[0].view, frames[2].view)


def test_existing_outputs_are_refused_and_untouched(strip, tmp_path):
    out = tmp_path / "frames"
    run(job_for(strip, f"{out}/", frames=2), device=FakeDevice([]))
    before = (out / "frame_0000.png").read_bytes()
    with pytest.raises(OutputExistsError, match="--overwrite"):
        run(job_for(strip, f"{out}/", frames=2), device=FakeDevice([]))
    assert (out / "frame_0000.png").read_bytes() == before


def test_skip_existing_renders_only_missing_frames(strip, tmp_path):
    out = tmp_path / "frames"
    run(job_for(strip, f"{out}/", frames=2), device=FakeDevice([]))
    log = []
    job = job_for(strip, f"{out}/", frames=4)
    job = replace(job, output=replace(job.output, existing="skip"))
    report = run(job, device=FakeDevice(log))
    assert (report.frames, report.skipped) == (2, 2)
    assert sorted(p.name for p in out.iterdir())[-2:] == ["frame_0002.png", "frame_0003.png"]


def test_frame_range_uses_the_camera_of_the_whole_sequence(strip, tmp_path):
    whole, part = [], []
    run(job_for(strip, tmp_path / "a/", loops=1), device=FakeDevice(whole))
    run(job_for(strip, tmp_path / "b/", loops=1, frame_range=((2, 3),)), device=FakeDevice(part))
    assert sorted(p.name for p in (tmp_path / "b").iterdir()) == ["frame_0002.png", "frame_0003.png"]
    np.testing.assert_array_equal(part[0].frames[0].view, whole[0].frames[2].view)
    np.testing.assert_array_equal(part[0].frames[1].matrices, whole[0].frames[3].matrices)


def test_loader_repairs_reach_the_report(tmp_path):
    model = str(builders.save(builders.unnormalised_weights(), tmp_path, "w", "glb"))
    report = run(job_for(model, tmp_path / "f/", frames=1), device=FakeDevice([]))
    assert any("renormalised" in w for w in report.warnings)
    assert report.to_json()["warnings"] == list(report.warnings)


def eye_azimuths(frames) -> np.ndarray:
    """Degrees round +Y of each frame's direction from the target to the camera (the camera's +z)."""
    eyes = np.array([f.view[2, :3].astype(np.float64) for f in frames])
    return np.degrees(np.unwrap(np.arctan2(eyes[:, 0], eyes[:, 2])))


def test_timed_turntables_spin_at_the_same_speed_whatever_the_clip(tmp_path):
    logs = {}
    for anim in ("hip-hop", "flair"):  # clips of different lengths
        logs[anim] = []
        job = RenderJob.from_options(
            {
                "anim": anim,
                "out": str(tmp_path / anim) + "/",
                "fps": 4,
                "size": "8x6",
                "msaa": 0,
                "turn_seconds": 2,
                "shade": "unlit",
            }
        )
        report = run(job, device=FakeDevice(logs[anim]))
        assert report.frames == 8  # no count: one turn, 2 s at 4 fps
    for frames in (logs["hip-hop"][0].frames, logs["flair"][0].frames):
        np.testing.assert_allclose(np.diff(eye_azimuths(frames)), 360 / 8, atol=1e-3)


def test_a_transparent_background_in_a_format_without_alpha_is_warned_about(strip, tmp_path):
    transparent = replace(
        job_for(strip, tmp_path / "a.mp4", frames=2),
        image=ImageSpec(width=8, height=6, msaa=0, background="transparent"),
    )
    report = run(transparent, device=FakeDevice([]))
    assert any("no alpha channel" in w and ".mp4" in w for w in report.warnings)
    assert report.to_json()["warnings"] == list(report.warnings)
    kept = replace(transparent, output=OutputSpec(path=str(tmp_path / "a/")))
    assert not any("alpha" in w for w in run(kept, device=FakeDevice([])).warnings)
    opaque = job_for(strip, tmp_path / "b.mp4", frames=2)
    assert not any("alpha" in w for w in run(opaque, device=FakeDevice([])).warnings)


def test_joints_view_report_has_the_legend(strip, tmp_path):
    job = replace(job_for(strip, tmp_path / "f/", frames=1), image=ImageSpec(width=8, height=6, shade="joints"))
    legend = run(job, device=FakeDevice([])).to_json()["joint_legend"]
    # joint 0 is pure red; joint 1 linear (0, 0.2045, 0.7), sRGB-encoded by hand: (0, 125, 218)
    assert legend == [
        {"skin": 0, "joint": 0, "name": "root", "colour": "#ff0000"},
        {"skin": 0, "joint": 1, "name": "tip", "colour": "#007dda"},
    ]
    assert "joint_legend" not in run(job_for(strip, tmp_path / "g/", frames=1), device=FakeDevice([])).to_json()


def test_joint_heat_map_reaches_the_renderer_and_unknown_names_are_explained(strip, tmp_path):
    from skinrender.errors import OptionError

    log = []
    weights = ImageSpec(width=8, height=6, shade="weights", joint="tip")
    run(replace(job_for(strip, tmp_path / "f/", frames=1), image=weights), device=FakeRecordingDevice(log))
    assert log[0].heat_joints == (1,)  # the strip's palette: root is matrix 0, tip matrix 1
    with pytest.raises(OptionError, match="did you mean tip") as caught:
        run(
            replace(job_for(strip, tmp_path / "g/", frames=1), image=replace(weights, joint="tips")),
            device=FakeDevice([]),
        )
    assert caught.value.spelled("flag").startswith("--joint tips:")
    with pytest.raises(OptionError, match="weights"):
        run(
            replace(job_for(strip, tmp_path / "h/", frames=1), image=replace(weights, shade="lit")),
            device=FakeDevice([]),
        )


def test_bones_are_the_joints_world_positions(strip, tmp_path):
    log = []
    job = replace(job_for(strip, tmp_path / "f/", frames=3), image=ImageSpec(width=8, height=6, bones=True))
    run(job, device=FakeDevice(log))
    last = log[0].frames[2].bones  # t = 0.5: root at (0.5, 0, 0), the tip 1 above it
    np.testing.assert_allclose(last.joints, [[0.5, 0, 0], [0.5, 1, 0]], atol=1e-6)
    np.testing.assert_allclose(last.segments, [[[0.5, 0, 0], [0.5, 1, 0]]], atol=1e-6)
    assert (
        log[0].frames[0].bones is not None
        and run(job_for(strip, tmp_path / "g/", frames=1), device=FakeDevice(log)) is not None
    )
    assert log[1].frames[0].bones is None


def test_exr_frames_carry_their_camera_and_time(strip, tmp_path):
    import OpenEXR

    log = []
    job = job_for(strip, tmp_path / "f/%02d.exr", frames=2)
    run(job, device=FakeDevice(log))
    header = OpenEXR.File(str(tmp_path / "f/01.exr")).header()
    frame = log[0].frames[1]
    np.testing.assert_allclose(header["worldToCamera"], (np.diag([1, 1, -1, 1]) @ frame.view).T, atol=1e-6)
    assert (header["frame"], header["frameTime"], header["model"]) == (1, 0.25, "strip.glb")
    assert header["software"].startswith("skinrender ")
