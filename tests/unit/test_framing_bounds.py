"""Constant start-up: the auto camera is placed from frames that bound every frame's pose, as
many whatever the frame count, and every chunk of a render gets the whole render's camera."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from skinrender import drawlist
from skinrender.anim.entries import entry_timing
from skinrender.camera import place_camera
from skinrender.job import CameraSpec, ImageSpec, OutputSpec, RenderJob, TimeSpec
from skinrender.limits import Limits
from skinrender.loading import load_model
from skinrender.pipeline import _hull, prepare
from skinrender.posing import resolve_timeline, world_poses
from skinrender.timing import EntryTiming, bounding_frames, plan_frames

MANY = 10**12  # above Limits.max_frames: these plans are never rendered frame by frame

# The strip's one clip "bend" lasts 1 s. At 4 fps its period is 4 frames; at speed 2 it is 2
# frames, at speed 0.5 8 frames: every period is a whole number of frames, so the kept frames
# must show exactly the poses of all frames.
TIMELINE = """
[[clip]]
anim = "bend"
start = 0.0

[[clip]]
anim = "bend"
start = 2.0
blend = 0.5
clock = "restart"
speed = 2.0

[[clip]]
anim = "bend"
start = 3.125
blend = 1.5
ease = "smoothstep"
speed = 0.5

[[clip]]
anim = "bend"
start = 4.0
blend = 0.25
clock = "restart"
"""


# Layers over the same base, with clip ranges and loop modes: the base's entries repeat every 1 s
# (4 frames), the layers' every 0.5 s (a 0.25 s range there and back), 2 s (half speed) and, for
# "once", move only during their one pass: one common period, whole in frames, so the kept frames
# must again show exactly the states of every frame.
LAYERED = (
    TIMELINE
    + """
[[layer]]
name = "tip"
weight = 0.5
mask = ["tip"]

[[layer.clip]]
anim = "bend"
start = 0.75
blend = 0.5
from = 0.25
to = 0.5
loop = "pingpong"

[[layer.clip]]
anim = "bend"
start = 5.0
speed = 0.5
clock = "restart"

[[layer]]
name = "once"
mode = "additive"
weight = 0.75

[[layer.clip]]
anim = "bend"
start = 1.5
loop = "once"
clock = "restart"
"""
)


def kept_frames(plan, timeline):
    """bounding_frames of ``timeline``, as the pipeline calls it."""

    def timings(entries):
        return [entry_timing(e, timeline.clips[e.clip]) for e in entries]

    return bounding_frames(plan, timings(timeline.entries), [timings(layer.entries) for layer in timeline.layers])


@pytest.fixture
def timeline_file(tmp_path):
    path = tmp_path / "shots.toml"
    path.write_text(TIMELINE)
    return str(path)


@pytest.fixture
def layered_file(tmp_path):
    path = tmp_path / "layered.toml"
    path.write_text(LAYERED)
    return str(path)


def _states(asset, timeline, times):
    """(F, 2E) each entry's local time where it shows (0 elsewhere) and its effective weight."""
    _, _, states = world_poses(asset, timeline, times)
    columns = []
    for local, weight in ((states.local_time, states.weight), *states.layers):
        columns += [np.where(weight > 0, local, 0.0), weight]
    return np.round(np.concatenate(columns, axis=1), 9)


@pytest.mark.parametrize("start", [0.0, -1.3, 2.1])
def test_the_kept_frames_show_every_state_of_a_long_render(strip, timeline_file, start):
    asset = load_model(strip)
    timeline = resolve_timeline(asset, timeline_file)
    plan = plan_frames(TimeSpec(fps=4, start=start, frames=2000), 1.0, max_frames=MANY)
    kept = kept_frames(plan, timeline)
    every = _states(asset, timeline, plan.time_of(np.arange(plan.total)))
    shown = {tuple(row) for row in _states(asset, timeline, plan.time_of(kept))}
    assert {tuple(row) for row in every} == shown  # brute force over all 2000 frames: the same poses
    assert len(kept) < 40


def test_the_kept_frames_do_not_grow_with_the_frame_count(strip, timeline_file):
    asset = load_model(strip)
    timeline = resolve_timeline(asset, timeline_file)
    counts = [
        len(kept_frames(plan_frames(TimeSpec(fps=4, frames=n), 1.0, max_frames=MANY), timeline))
        for n in (2_000, 10_000_000, 10**9)
    ]
    assert counts[0] == counts[1] == counts[2]


def test_a_fade_in_keeps_one_rest_frame_and_every_blend_frame(strip):
    asset = load_model(strip)
    timeline = resolve_timeline(asset, "bend@1+0.5")  # rest pose before 1 s, then a 0.5 s fade in
    plan = plan_frames(TimeSpec(fps=10, frames=100), 1.0, max_frames=MANY)
    kept = kept_frames(plan, timeline)
    # frame 0 (rest), frames 9..15 (the blend 10..14, one either side), then a period and one: 15..25
    np.testing.assert_array_equal(kept, [0, *range(9, 26)])


def test_a_zero_length_clip_needs_one_frame():
    plan = plan_frames(TimeSpec(fps=30, frames=10**9), 0.0, max_frames=MANY)
    kept = bounding_frames(plan, [EntryTiming(0.0, 0.0, 0.0)])
    np.testing.assert_array_equal(kept, [0])


@pytest.mark.parametrize("start", [0.0, -1.3, 2.1])
def test_the_kept_frames_of_a_layered_timeline_show_every_state(strip, layered_file, start):
    asset = load_model(strip)
    timeline = resolve_timeline(asset, layered_file)
    assert len(timeline.layers) == 2
    plan = plan_frames(TimeSpec(fps=4, start=start, frames=2000), 1.0, max_frames=MANY)
    kept = kept_frames(plan, timeline)
    every = _states(asset, timeline, plan.time_of(np.arange(plan.total)))
    shown = {tuple(row) for row in _states(asset, timeline, plan.time_of(kept))}
    assert {tuple(row) for row in every} == shown  # brute force over all 2000 frames: the same poses
    assert len(kept) < 60
    assert len(kept_frames(plan_frames(TimeSpec(fps=4, frames=10**9), 1.0, max_frames=MANY), timeline)) == len(
        kept_frames(plan_frames(TimeSpec(fps=4, frames=2000), 1.0, max_frames=MANY), timeline)
    )


def test_layers_whose_periods_share_no_short_multiple_keep_every_frame_they_overlap():
    plan = plan_frames(TimeSpec(fps=10, frames=100), 1.0, max_frames=MANY)
    base, layer = [EntryTiming(0.0, 0.0, 1.0)], [EntryTiming(2.0, 0.0, 0.7)]
    # before 2 s the base alone: one period (10 frames) and one; from 2 s the pose need not repeat
    np.testing.assert_array_equal(bounding_frames(plan, base, [layer]), [*range(0, 11), *range(20, 100)])
    # 0.5 s divides 1 s: one common period of 1 s from 2 s on
    np.testing.assert_array_equal(
        bounding_frames(plan, base, [[EntryTiming(2.0, 0.0, 0.5)]]), [*range(0, 11), *range(20, 31)]
    )


@pytest.mark.parametrize("shots", ["timeline_file", "layered_file"])
def test_hull_of_the_kept_frames_equals_the_hull_of_every_frame(strip, shots, request):
    asset = load_model(strip)
    timeline = resolve_timeline(asset, request.getfixturevalue(shots))
    plan = plan_frames(TimeSpec(fps=4, start=-0.75, frames=600), 1.0, max_frames=MANY)
    draw_list = drawlist.build_draw_list(asset)
    world, weights, _ = world_poses(asset, timeline, plan.time_of(np.arange(plan.total)))
    model = drawlist.build_bounds_model(asset, draw_list, weights)
    lo, hi = drawlist.frame_bounds(model, drawlist.frame_matrices(asset, draw_list, world))
    kept, every = _hull(asset, timeline, draw_list, plan, 256), drawlist.box_corners(lo, hi).reshape(-1, 3)
    np.testing.assert_allclose(kept, every, atol=1e-12)
    spec = CameraSpec(turntable=True, elevation=25)  # hence the camera: the same as from every frame
    fast, brute = (place_camera(spec, hull, 1.5, plan.total, plan.step) for hull in (kept, every))
    np.testing.assert_allclose(fast.projection, brute.projection, atol=1e-12)
    turns = np.linspace(0, 1, 7)
    np.testing.assert_allclose(fast.views(turns), brute.views(turns), atol=1e-12)


def _job(model, turntable=False, **time):
    return RenderJob(
        model=model,
        timeline="bend",
        output=OutputSpec(path="unused/"),
        time=TimeSpec(fps=4, **time),
        image=ImageSpec(width=64, height=48, msaa=0),
        camera=CameraSpec(turntable=turntable),
        limits=Limits(max_frames=MANY),
    )


def test_framing_of_a_long_render_equals_framing_of_one_period(strip):
    one = prepare(_job(strip, frames=4))
    long = prepare(_job(strip, frames=4_000_000))
    np.testing.assert_array_equal(long.camera.projection, one.camera.projection)
    np.testing.assert_array_equal(long.camera.views(np.array([0.5])), one.camera.views(np.array([0.5])))
    assert long.camera.distance == one.camera.distance > 0


def test_the_camera_of_a_chunk_is_the_camera_of_the_whole_render(strip):
    whole = prepare(_job(strip, turntable=True, frames=1000))
    chunk = prepare(_job(strip, turntable=True, frames=1000, frame_range=((600, 700),)))
    np.testing.assert_array_equal(chunk.camera.projection, whole.camera.projection)
    part = list(chunk.frame_inputs(range(600, 701)))
    every = list(whole.frame_inputs(range(1000)))[600:701]
    for a, b in zip(part, every):
        np.testing.assert_array_equal(a.view, b.view)
        np.testing.assert_array_equal(a.projection, b.projection)
    assert not np.array_equal(part[0].view, part[50].view)  # a turntable: the views do move


def test_frame_inputs_hold_one_chunk_whatever_the_frame_count(strip):
    prepared = prepare(_job(strip, frames=10**9))
    assert prepared.plan.indices == range(10**9)  # a range, not an array of a trillion frames
    first = next(prepared.frame_inputs(prepared.plan.indices))
    assert first.view.shape == (4, 4)
    assert replace(prepared.plan, indices=range(0)).total == 10**9
