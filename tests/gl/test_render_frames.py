"""skinrender.render_frames: a sequence in memory under the one camera `render` places for it
(issue #23: frames from render_frame in a loop are framed one by one, so a walk jitters)."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

import skinrender
from skinrender.errors import OptionError
from tests.fixtures import builders

pytestmark = pytest.mark.gl

# builders.walker_with_control travels (1, 0, 2) over its 1 s walk: a framing that follows it shows.
LOOK = {"anim": "walk", "size": (48, 48), "msaa": 0, "shade": "mask", "front": "+z"}
OPTIONS = {**LOOK, "fps": 4, "frames": 4}


@pytest.fixture
def walker(tmp_path) -> str:
    return str(builders.save(builders.walker_with_control(), tmp_path, "walker"))


def test_render_frames_are_the_frames_render_writes(gl_ctx, walker, tmp_path):
    frames = list(skinrender.render_frames(walker, **OPTIONS))
    skinrender.run(model=walker, out=str(tmp_path / "frames/"), **OPTIONS)
    written = [iio.imread(tmp_path / "frames" / f"frame_{i:04d}.png") for i in range(4)]
    assert len(frames) == 4 and all(f.shape == (48, 48, 4) and f.dtype == np.uint8 for f in frames)
    for frame, png in zip(frames, written):
        np.testing.assert_array_equal(frame[..., :3], png[..., :3])  # the PNG of an opaque background is RGB
    assert not np.array_equal(frames[0], frames[2])  # the walker does move in the picture


def test_every_frame_has_the_sequences_camera_not_its_own(gl_ctx, walker):
    frames = list(skinrender.render_frames(walker, **OPTIONS))
    for k in range(4):
        (alone,) = skinrender.render_frames(walker, **OPTIONS, frame_range=str(k))
        np.testing.assert_array_equal(alone, frames[k])  # one camera, whichever frames are rendered
    # render_frame frames its one pose, so its pictures of the moving walker are framed differently.
    single = [skinrender.render_frame(walker, time=k / 4, **LOOK) for k in (1, 2)]
    assert not np.array_equal(single[0], frames[1]) or not np.array_equal(single[1], frames[2])


def test_render_frames_writes_nothing(walker):
    with pytest.raises(OptionError, match="^out: render_frames returns the frames, in memory"):
        skinrender.render_frames(walker, out="frames/")
