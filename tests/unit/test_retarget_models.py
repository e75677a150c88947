"""Retargeting between the real Mixamo characters (skipped without ../shared/models): Michelle's
joints rest with Blender's local axes, Xbot's with none, so auto retargets; every mapped bone of
Xbot then points where Michelle's points, frame by frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from skinrender.anim import local_to_model, sample_clip
from skinrender.anim.roles import find_roles
from skinrender.gltf import load_asset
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
