"""Retargeting between the real Mixamo characters (skipped without ../shared/models): Michelle's
joints rest with Blender's local axes, Xbot's with none, so auto retargets; every mapped bone of
Xbot then points where Michelle's points, frame by frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from skinrender.anim import local_to_model, rest_pose, sample_clip
from skinrender.anim.roles import find_roles
from skinrender.gltf import load_asset
from skinrender.maths import quat
from skinrender.posing import resolve_timeline

MODELS = Path(__file__).resolve().parents[3] / "shared" / "models"

pytestmark = [
    pytest.mark.models,
    pytest.mark.skipif(
        not (MODELS / "Xbot.glb").is_file() or not (MODELS / "Michelle.glb").is_file(),
        reason=f"Xbot.glb and Michelle.glb not present at {MODELS}",
    ),
]
BONES = [("spine", "chest"), ("neck", "head"), ("leftUpperArm", "leftLowerArm"), ("leftLowerArm", "leftHand")]
BONES += [("rightUpperLeg", "rightLowerLeg"), ("rightLowerLeg", "rightFoot"), ("leftFoot", "leftToes")]


def test_xbot_bones_point_where_michelles_do_in_the_samba():
    xbot, michelle = load_asset(str(MODELS / "Xbot.glb")), load_asset(str(MODELS / "Michelle.glb"))
    timeline = resolve_timeline(xbot, f"{MODELS / 'Michelle.glb'}:SambaDance")
    clip = timeline.clips[timeline.entries[0].clip]
    assert clip.name.endswith("Michelle.glb:SambaDance") and len(clip.channels) == 53  # 52 roles + the hips' travel
    times = np.linspace(0.5, 18.0, 60)
    p_m = local_to_model(michelle.nodes, sample_clip(michelle.clips[0], michelle.nodes, times))[..., :3, 3]
    p_x = local_to_model(xbot.nodes, sample_clip(clip, xbot.nodes, times))[..., :3, 3]
    # Between keys LINEAR slerps differ a little from the source's: compare at its key times too.
    keys = clip.channels[0].times
    k_m = local_to_model(michelle.nodes, sample_clip(michelle.clips[0], michelle.nodes, keys))[..., :3, 3]
    k_x = local_to_model(xbot.nodes, sample_clip(clip, xbot.nodes, keys))[..., :3, 3]
    r_m, r_x = find_roles(michelle.nodes, michelle.skins), find_roles(xbot.nodes, xbot.skins)

    def direction(p, roles, a, b):
        d = p[:, roles[b]] - p[:, roles[a]]
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    for a, b in BONES:  # both face +Z: Y is the identity
        np.testing.assert_allclose(direction(k_x, r_x, a, b), direction(k_m, r_m, a, b), atol=1e-5, err_msg=a)
        cos = np.einsum("ij,ij->i", direction(p_x, r_x, a, b), direction(p_m, r_m, a, b))
        assert cos.min() > 0.999, a


BVH = MODELS.parent / "bvh"
X_DOWN = np.array([-np.sin(np.pi / 4), 0.0, 0.0, np.cos(np.pi / 4)])  # -90 deg about X: +Z up onto +Y


@pytest.mark.skipif(not (BVH / "mocap_xzy.bvh").is_file(), reason=f"BVH files not present at {BVH}")
@pytest.mark.parametrize(
    ("name", "turn"),
    [
        # Z-up rest and motion, the actor facing -Z once stood up: a half turn faces Xbot's +Z
        ("mocap_xzy.bvh", np.array([0.0, 1.0, 0.0, 0.0])),
        # Y-up rest facing +Z (no turn), Z-up motion
        ("mocap_fingers.bvh", np.array([0.0, 0.0, 0.0, 1.0])),
    ],
)
@pytest.mark.parametrize("character", ["Xbot.glb", "Michelle.glb", "Soldier.glb"])
def test_real_motion_capture_points_every_bone_as_the_actor_does(name, turn, character):
    from skinrender.bvh import load_bvh
    from skinrender.limits import Limits

    if not (MODELS / character).is_file():
        pytest.skip(f"{character} not present at {MODELS}")
    xbot = load_asset(str(MODELS / character))  # the target, whichever character
    source = load_bvh(str(BVH / name), Limits())
    timeline = resolve_timeline(xbot, str(BVH / name))
    clip = timeline.clips[timeline.entries[0].clip]
    keys = clip.channels[0].times
    assert len(keys) == len(source.clips[0].channels[0].times)  # keyed at the file's frames
    p_s = local_to_model(source.nodes, sample_clip(source.clips[0], source.nodes, keys))[..., :3, 3]
    p_x = local_to_model(xbot.nodes, sample_clip(clip, xbot.nodes, keys))[..., :3, 3]
    r_s, r_x = find_roles(source.nodes), find_roles(xbot.nodes, xbot.skins)
    # ``turn`` faces the actor along +Z; the character faces its own forward, cross(L - R, up) of
    # its rest upper legs (Soldier faces -Z): the turn about +Y from +Z onto it comes on top.
    rest = local_to_model(xbot.nodes, rest_pose(xbot.nodes, 1))[0, :, :3, 3]
    across = rest[r_x["leftUpperLeg"]] - rest[r_x["rightUpperLeg"]]
    angle = np.arctan2(-across[2], across[0])  # forward = cross(across, +Y) = (-across.z, 0, across.x)
    turn = quat.multiply(np.array([0.0, np.sin(angle / 2), 0.0, np.cos(angle / 2)]), turn)
    # Bones whose two joints are parent and child in the file (mocap_xzy's Neck1 between Neck
    # and Head has no role: its turn is not carried over, so that bone is not compared).
    for a, b in BONES:
        if b not in r_s or source.nodes.parent[r_s[b]] != r_s[a]:
            continue
        d_s = quat.rotate(turn, quat.rotate(X_DOWN, p_s[:, r_s[b]] - p_s[:, r_s[a]]))
        d_x = p_x[:, r_x[b]] - p_x[:, r_x[a]]
        np.testing.assert_allclose(
            d_x / np.linalg.norm(d_x, axis=1, keepdims=True),
            d_s / np.linalg.norm(d_s, axis=1, keepdims=True),
            atol=1e-5,
            err_msg=a,
        )
    # The hips: height over the ground scaled by the ratio of the rest hips heights over the feet
    # (the file's rest up is z for mocap_xzy, y for mocap_fingers; its motion is z-up in both).
    up = 2 if name == "mocap_xzy.bvh" else 1
    feet = ("leftFoot", "rightFoot", "leftToes", "rightToes")  # those each rig has (mocap_fingers: no toes)
    feet_s, feet_x = [r_s[r] for r in feet if r in r_s], [r_x[r] for r in feet if r in r_x]
    rest_s = local_to_model(source.nodes, rest_pose(source.nodes, 1))[0, :, :3, 3]
    rest_x = local_to_model(xbot.nodes, rest_pose(xbot.nodes, 1))[0, :, :3, 3]
    ground_x = rest_x[feet_x, 1].min()
    k = (rest_x[r_x["hips"], 1] - ground_x) / (rest_s[r_s["hips"], up] - rest_s[feet_s, up].min())
    ground_s = p_s[:, feet_s, 2].min()
    np.testing.assert_allclose(p_x[:, r_x["hips"], 1], ground_x + k * (p_s[:, r_s["hips"], 2] - ground_s), atol=1e-5)
