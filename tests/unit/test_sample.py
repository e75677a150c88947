"""Clip sampling: validity, then values worked by hand (DESIGN.md section 3)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from anim_assets import axis_angle, channel, make_clip, make_nodes

from fixtures import builders
from skinrender.anim.sample import clip_time, sample_clip
from skinrender.asset import Channel
from skinrender.gltf import load_asset
from skinrender.maths import quat


def tx(values) -> np.ndarray:
    """Translation keys (x, 0, 0)."""
    return np.stack([np.asarray(values, float), np.zeros(len(values)), np.zeros(len(values))], axis=1)


# ---- clip_time -------------------------------------------------------------------------------


def test_clip_time_wraps_into_one_loop():
    t = np.array([0.0, 0.5, 1.0, 2.25, -0.25, -1.0, -3.5])
    np.testing.assert_allclose(clip_time(t, 1.0), [0.0, 0.5, 0.0, 0.25, 0.75, 0.0, 0.5])


def test_clip_time_tiny_negative_time_is_the_seam_not_duration():
    out = clip_time(np.array([-1e-20]), 2.0)
    np.testing.assert_array_equal(out, [0.0])


def test_clip_time_zero_length_clip_is_zero_never_nan():
    np.testing.assert_array_equal(clip_time(np.array([-2.0, 0.0, 5.0]), 0.0), [0.0, 0.0, 0.0])


@pytest.mark.parametrize("duration", [-1.0, np.nan, np.inf])
def test_clip_time_rejects_bad_duration(duration):
    with pytest.raises(ValueError, match="duration"):
        clip_time(np.zeros(2), duration)


# ---- validity ------------------------------------------------------------------------------


def test_sample_rejects_bad_times():
    nodes = make_nodes([-1])
    clip = make_clip([channel(0, "translation", [0, 1], tx([0, 1]))])
    with pytest.raises(ValueError, match=r"\(F,\)"):
        sample_clip(clip, nodes, np.zeros((2, 2)))
    with pytest.raises(ValueError, match="NaN"):
        sample_clip(clip, nodes, np.array([0.0, np.nan]))


@pytest.mark.parametrize(
    "bad, message",
    [
        (channel(3, "translation", [0, 1], tx([0, 1])), "node 3 out of range"),
        (channel(0, "translation", [0, 1], np.zeros((2, 4))), r"must have shape \(2, 3\)"),
        (channel(0, "rotation", [0, 1], np.zeros((2, 3))), r"must have shape \(2, 4\)"),
        (channel(0, "scale", [0, 1], np.zeros((2, 3)), "CUBICSPLINE"), r"\(2, 3, 3\)"),
        (channel(0, "translation", [1, 0], tx([0, 1])), "strictly increasing"),
        (channel(0, "translation", [], np.zeros((0, 3))), "non-empty"),
        (channel(0, "weights", [0, 1], np.zeros((2, 3))), r"must have shape \(2, 2\)"),
    ],
)
def test_sample_rejects_inconsistent_channels(bad, message):
    nodes = make_nodes([-1], weight_counts=[2])
    with pytest.raises(ValueError, match=message):
        sample_clip(make_clip([bad]), nodes, np.zeros(1))


# ---- numeric -------------------------------------------------------------------------------


def test_step_holds_previous_key_and_takes_the_key_exactly_at_its_time():
    clip = make_clip([channel(0, "translation", [0, 1, 2], tx([0, 10, 20]), "STEP")])
    t = np.array([-1.0, 0.0, 0.5, 1.0, 1.999, 2.0, 3.0])
    pose = sample_clip(clip, make_nodes([-1]), t)
    np.testing.assert_array_equal(pose.translation[:, 0, 0], [0, 0, 0, 10, 10, 20, 20])


def test_linear_lerps_and_holds_outside_the_keys():
    clip = make_clip([channel(0, "translation", [1, 2, 4], tx([10, 20, 0]))])
    t = np.array([0.0, 1.0, 1.25, 2.0, 3.0, 4.0, 9.0])
    pose = sample_clip(clip, make_nodes([-1]), t)
    np.testing.assert_allclose(pose.translation[:, 0, 0], [10, 10, 12.5, 20, 10, 0, 0])


def test_channels_with_different_key_counts_in_one_group():
    clip = make_clip(
        [
            channel(0, "translation", [0, 2], tx([0, 4])),
            channel(1, "translation", [0, 1, 2], tx([0, 10, 0])),
        ]
    )
    pose = sample_clip(clip, make_nodes([-1, 0]), np.array([0.5, 1.5]))
    np.testing.assert_allclose(pose.translation[:, :, 0], [[1.0, 5.0], [3.0, 5.0]])


def test_linear_rotation_slerps_the_short_way_across_a_sign_flip():
    # key 1 is stored as -q(z, 90): the same rotation, in the other hemisphere.
    keys = np.stack([axis_angle([0, 0, 1], 0), -axis_angle([0, 0, 1], 90)])
    pose = sample_clip(make_clip([channel(0, "rotation", [0, 1], keys)]), make_nodes([-1]), np.array([0.5]))
    np.testing.assert_allclose(
        quat.to_matrix(pose.rotation[0, 0]), quat.to_matrix(axis_angle([0, 0, 1], 45)), atol=1e-14
    )


def test_cubicspline_hand_worked_hermite():
    # Keys at t=0 and t=2 (interval 2): p0=0 with out-tangent 1/s, p1=1 with in-tangent 0.
    # At t=1, s=0.5: h00=0.5, h10=0.125, h01=0.5, h11=-0.125, tangents times the interval 2:
    # 0.5*0 + 0.125*(1*2) + 0.5*1 - 0.125*(0*2) = 0.75.
    values = np.zeros((2, 3, 3))
    values[0, 2, 0] = 1.0  # key 0 out-tangent
    values[1, 1, 0] = 1.0  # key 1 value
    values[1, 0, 0] = 0.0  # key 1 in-tangent
    clip = make_clip([channel(0, "translation", [0, 2], values, "CUBICSPLINE")])
    pose = sample_clip(clip, make_nodes([-1]), np.array([-1.0, 0.0, 1.0, 2.0, 3.0]))
    np.testing.assert_allclose(pose.translation[:, 0, 0], [0.0, 0.0, 0.75, 1.0, 1.0])


def test_cubicspline_rotation_is_normalised():
    values = np.zeros((2, 3, 4))
    values[0, 1] = axis_angle([0, 1, 0], 0)
    values[1, 1] = axis_angle([0, 1, 0], 120)
    values[:, 0] = values[:, 2] = [0.3, 0.1, 0.0, 0.2]
    clip = make_clip([channel(0, "rotation", [0, 1], values, "CUBICSPLINE")])
    pose = sample_clip(clip, make_nodes([-1]), np.linspace(0, 1, 9))
    np.testing.assert_allclose(np.linalg.norm(pose.rotation[:, 0], axis=-1), 1.0, atol=1e-14)


def test_loop_seam_samples_like_time_zero():
    clip = make_clip([channel(0, "translation", [0, 0.5, 1.5], tx([3, 7, 5]))])
    nodes = make_nodes([-1])
    t = clip_time(np.array([0.0, clip.duration, 2 * clip.duration, -clip.duration]), clip.duration)
    pose = sample_clip(clip, nodes, t)
    np.testing.assert_array_equal(pose.translation[:, 0, 0], [3, 3, 3, 3])


def test_negative_time_wraps_to_the_end_of_the_loop():
    clip = make_clip([channel(0, "translation", [0, 2], tx([0, 8]))])
    pose = sample_clip(clip, make_nodes([-1]), clip_time(np.array([-0.5]), clip.duration))
    np.testing.assert_allclose(pose.translation[0, 0, 0], 6.0)  # t = 1.5 -> 8 * 1.5 / 2


def test_zero_length_clip_holds_its_single_key():
    clip = make_clip(
        [channel(0, "scale", [0], [[2.0, 3.0, 4.0]]), channel(0, "rotation", [0], [axis_angle([1, 0, 0], 30)])]
    )
    assert clip.duration == 0.0
    pose = sample_clip(clip, make_nodes([-1]), clip_time(np.array([0.0, 1.0, -7.0]), clip.duration))
    np.testing.assert_array_equal(pose.scale[:, 0], [[2, 3, 4]] * 3)
    np.testing.assert_allclose(pose.rotation[:, 0], [axis_angle([1, 0, 0], 30)] * 3)


def test_unanimated_nodes_keep_rest_and_are_not_marked_animated():
    nodes = make_nodes(
        [-1, 0, 0],
        translation=[[0, 0, 0], [1, 2, 3], [4, 5, 6]],
        rotation=[[0, 0, 0, 1], axis_angle([0, 1, 0], 10), [0, 0, 0, 1]],
        weight_counts=[0, 0, 2],
        rest_weights=[0.25, 0.5],
    )
    clip = make_clip(
        [channel(0, "translation", [0, 1], tx([0, 1])), channel(2, "weights", [0, 1], [[0.0, 1.0], [1.0, 0.0]])]
    )
    pose = sample_clip(clip, nodes, np.array([0.25, 0.75]))
    np.testing.assert_array_equal(pose.animated, [True, False, False])  # weights are not TRS
    np.testing.assert_array_equal(pose.translation[:, 1], [[1, 2, 3]] * 2)
    np.testing.assert_array_equal(pose.rotation[:, 1], [axis_angle([0, 1, 0], 10)] * 2)
    np.testing.assert_array_equal(pose.scale, np.ones((2, 3, 3)))
    np.testing.assert_allclose(pose.weights, [[0.25, 0.75], [0.75, 0.25]])


def test_unanimated_morph_weights_keep_rest_values():
    nodes = make_nodes([-1, -1], weight_counts=[1, 2], rest_weights=[0.1, 0.2, 0.3])
    clip = make_clip([channel(0, "weights", [0, 1], [[0.0], [1.0]], "STEP")])
    pose = sample_clip(clip, nodes, np.array([0.5, 1.0]))
    np.testing.assert_allclose(pose.weights, [[0.0, 0.2, 0.3], [1.0, 0.2, 0.3]])


MODELS = Path(__file__).resolve().parents[3] / "shared" / "models"


@pytest.mark.models
def test_xbot_clips_sample_to_finite_unit_poses_that_loop():
    xbot = MODELS / "Xbot.glb"
    if not xbot.is_file():
        pytest.skip(f"{xbot} not present")
    load_asset = pytest.importorskip("skinrender.gltf").load_asset
    asset = load_asset(str(xbot))
    for clip in asset.clips:
        t = clip_time(np.array([0.0, 0.37, clip.duration, 2 * clip.duration]), clip.duration)
        pose = sample_clip(clip, asset.nodes, t)
        assert np.all(np.isfinite(pose.translation)) and np.all(np.isfinite(pose.scale))
        np.testing.assert_allclose(np.linalg.norm(pose.rotation, axis=-1), 1.0, atol=1e-6)
        np.testing.assert_array_equal(pose.rotation[2], pose.rotation[0])  # the seam samples like t=0
        np.testing.assert_array_equal(pose.rotation[3], pose.rotation[0])


# ---- channels that share a sampler ---------------------------------------------------------------


def _count_sampled(monkeypatch) -> list[int]:
    """Record how many distinct samplers each interpolation pass evaluates."""
    from skinrender.anim import sample

    counts: list[int] = []
    real = sample._interpolate

    def counting(group, *args):
        counts.append(len(group))
        return real(group, *args)

    monkeypatch.setattr(sample, "_interpolate", counting)
    return counts


def test_channels_sharing_a_sampler_are_sampled_once_and_pose_like_unshared_ones(monkeypatch):
    #   0   1   2   3     four roots turned by one shared rotation sampler,
    #   4   5             two moved by one shared translation sampler, node 4 also by its own scale
    nodes = make_nodes([-1] * 6)
    times = np.array([0.0, 0.5, 2.0])
    turn = np.stack([axis_angle([0, 1, 0], a) for a in (0.0, 90.0, 170.0)])
    shared_rotation = channel(0, "rotation", times, turn)
    shared_move = channel(4, "translation", times, tx([0.0, 2.0, -1.0]), "STEP")
    channels = [
        shared_rotation,
        *(Channel(n, "rotation", "LINEAR", shared_rotation.times, shared_rotation.values) for n in (1, 2, 3)),
        shared_move,
        Channel(5, "translation", "STEP", shared_move.times, shared_move.values),
        channel(4, "scale", [0.0, 1.0], [[1, 1, 1], [3, 3, 3]]),
    ]
    at = np.array([-1.0, 0.0, 0.25, 0.5, 1.25, 2.0, 5.0])
    counts = _count_sampled(monkeypatch)
    pose = sample_clip(make_clip(channels), nodes, at)
    assert sorted(counts) == [1, 1, 1]  # rotation, translation, scale: each sampler once

    # The same clip with every channel holding its own copy of the keys: nothing shared.
    unshared = [Channel(c.node, c.path, c.interpolation, c.times.copy(), c.values.copy()) for c in channels]
    counts.clear()
    expected = sample_clip(make_clip(unshared), nodes, at)
    assert sorted(counts) == [1, 2, 4]
    for field in ("translation", "rotation", "scale", "weights", "animated"):
        np.testing.assert_array_equal(getattr(pose, field), getattr(expected, field), err_msg=field)
    # And the values by hand: a quarter turn half way to the second key, held STEP moves.
    np.testing.assert_allclose(pose.rotation[2, :4], [axis_angle([0, 1, 0], 45.0)] * 4, atol=1e-12)
    np.testing.assert_array_equal(pose.translation[4, 4:], [[2.0, 0, 0]] * 2)


def test_loaded_channels_of_one_sampler_or_of_the_same_accessors_share_their_keys(tmp_path, monkeypatch):
    times = np.array([0.0, 1.0], np.float32)
    moves = np.array([[0, 0, 0], [1, 2, 3]], np.float32)
    blob = times.tobytes() + moves.tobytes()
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [{}, {}, {}],
        "buffers": [{"byteLength": len(blob)}],
        "bufferViews": [{"buffer": 0, "byteLength": 8}, {"buffer": 0, "byteOffset": 8, "byteLength": 24}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0.0], "max": [1.0]},
            {"bufferView": 1, "componentType": 5126, "count": 2, "type": "VEC3"},
        ],
        "animations": [
            {
                # samplers 0 and 1 read the same accessors: one set of keys for all three channels
                "samplers": [{"input": 0, "output": 1}, {"input": 0, "output": 1}],
                "channels": [
                    {"sampler": 0, "target": {"node": 0, "path": "translation"}},
                    {"sampler": 0, "target": {"node": 1, "path": "translation"}},
                    {"sampler": 1, "target": {"node": 2, "path": "translation"}},
                ],
            }
        ],
    }
    asset = load_asset(builders.save_dict(doc, blob, tmp_path, "shared", "glb"))
    counts = _count_sampled(monkeypatch)
    pose = sample_clip(asset.clips[0], asset.nodes, np.array([0.5]))
    assert counts == [1]
    np.testing.assert_allclose(pose.translation[0], [[0.5, 1.0, 1.5]] * 3)
