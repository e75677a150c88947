"""BVH forward kinematics checked against an independent implementation: the ``pybvh`` package
(the tests' extra). Every frame's world joint positions of the real captures in ../shared/bvh and
of a generated file with every Euler order agree to 1e-4 (the files' units)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from skinrender.anim.hierarchy import local_to_model
from skinrender.anim.sample import sample_clip
from skinrender.bvh import load_bvh
from skinrender.limits import Limits

pybvh = pytest.importorskip("pybvh")

SHARED = Path(__file__).resolve().parents[3] / "shared" / "bvh"
CAPTURES = ["mocap_xzy.bvh", "mocap_fingers.bvh"]
ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]


def world_positions(path: str) -> np.ndarray:
    """(F, N, 3) world positions of every node at every frame, in the file's node order, through
    skinrender's own sampling and hierarchy."""
    asset = load_bvh(path, Limits())
    (clip,) = asset.clips
    times = clip.channels[0].times  # the frames' own times: no wrap at the clip's end
    world = local_to_model(asset.nodes, sample_clip(clip, asset.nodes, times))
    return world[:, asset.nodes.sorted_index][..., :3, 3]


def reference_positions(path: str) -> np.ndarray:
    # world_up given: pybvh's up guess only centres positions, and would warn on a Y-up rest under Z-up motion
    return pybvh.frames_to_node_positions(pybvh.read_bvh_file(path, world_up="+y"))


@pytest.mark.parametrize("name", CAPTURES)
def test_real_captures_pose_as_pybvh_poses_them(name):
    path = SHARED / name
    if not path.is_file():
        pytest.skip(f"{path} is absent (../shared/bvh holds the real captures)")
    ours, theirs = world_positions(str(path)), reference_positions(str(path))
    assert ours.shape == theirs.shape and ours.shape[0] > 1
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-4)
    assert np.ptp(theirs, axis=0).max() > 0.5  # the joints move: the check is not of a still pose


def generated(folder: Path) -> Path:
    """A chain with each Euler order in turn, random angles and root positions over 20 frames."""
    rng = np.random.default_rng(7)
    text = [
        "HIERARCHY",
        "ROOT j0",
        "{",
        "OFFSET 1 2 3",
        f"CHANNELS 6 Xposition Yposition Zposition {' '.join(a + 'rotation' for a in ORDERS[0])}",
    ]
    for k, order in enumerate(ORDERS[1:], start=1):
        text += [
            f"JOINT j{k}",
            "{",
            f"OFFSET {k} {2 * k - 3} {-k}",
            f"CHANNELS 3 {' '.join(a + 'rotation' for a in order)}",
        ]
    text += ["End Site", "{", "OFFSET 0 4 1", "}"] + ["}"] * len(ORDERS)
    frames = np.concatenate([rng.uniform(-50, 50, (20, 3)), rng.uniform(-180, 180, (20, 3 * len(ORDERS)))], axis=1)
    text += ["MOTION", "Frames: 20", "Frame Time: 0.04"] + [" ".join(f"{v:.6f}" for v in row) for row in frames]
    path = folder / "orders.bvh"
    path.write_text("\n".join(text) + "\n")
    return path


def test_every_euler_order_poses_as_pybvh_poses_it(tmp_path):
    path = str(generated(tmp_path))
    np.testing.assert_allclose(world_positions(path), reference_positions(path), rtol=0, atol=1e-9)
