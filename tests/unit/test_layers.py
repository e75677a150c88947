"""Layers, clip ranges, loop modes and root motion (DESIGN.md section 4b), worked by hand.

The rig used throughout::

    node 0 "hips"  (rest translation (0, 0, 0))
      `-- node 1 "spine"  (rest translation (0, 1, 0))
            `-- node 2 "head"  (rest translation (0, 1, 0))
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from anim_assets import axis_angle, channel, make_asset, make_clip, make_nodes, make_skin

from skinrender.anim.entries import TimelineEntry, entry_clip_times
from skinrender.anim.hierarchy import local_to_model, subtree_mask
from skinrender.anim.layers import Layer
from skinrender.anim.rootmotion import body_joint
from skinrender.anim.timeline import Timeline, evaluate_timeline
from skinrender.errors import TimelineError
from skinrender.posing import timeline_length, world_poses
from skinrender.timeline_spec import load_timeline_file

X90, Z30, Z90 = axis_angle([1, 0, 0], 90), axis_angle([0, 0, 1], 30), axis_angle([0, 0, 1], 90)
NODES = replace(make_nodes([-1, 0, 1], translation=[[0, 0, 0], [0, 1, 0], [0, 1, 0]]), names=("hips", "spine", "head"))


def constant(node: int, path: str, value, duration: float = 1.0):
    return channel(node, path, [0.0, duration], [value, value])


# base: hips at (1, 0, 0), spine at (0, 2, 0), hips turned 30 deg about z; all held for 1 s
BASE = make_clip(
    [constant(0, "translation", [1, 0, 0]), constant(1, "translation", [0, 2, 0]), constant(0, "rotation", Z30)],
    "base",
    0,
)
# lift: hips to (5, 0, 0), spine to (0, 4, 0) and turned 90 deg about x
LIFT = make_clip(
    [constant(0, "translation", [5, 0, 0]), constant(1, "translation", [0, 4, 0]), constant(1, "rotation", X90)],
    "lift",
    1,
)
# slide: hips translate (0,0,0) -> (2,0,0) and turn 0 -> 90 deg about z over 1 s
SLIDE = make_clip(
    [channel(0, "translation", [0, 1], [[0, 0, 0], [2, 0, 0]]), channel(0, "rotation", [0, 1], [[0, 0, 0, 1], Z90])],
    "slide",
    2,
)
# still: hips held at (3, 3, 3), spine held at 45 deg about y: a constant clip
STILL = make_clip(
    [constant(0, "translation", [3, 3, 3]), constant(1, "rotation", axis_angle([0, 1, 0], 45))], "still", 3
)
CLIPS = (BASE, LIFT, SLIDE, STILL)
ASSET = make_asset(NODES, CLIPS, "rig.glb")


def write(tmp_path, doc: dict, name: str = "t.json") -> str:
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return str(path)


def pose_of(tmp_path, doc: dict, times=(0.5,)):
    timeline = load_timeline_file(write(tmp_path, doc), ASSET)
    return evaluate_timeline(timeline, NODES, np.asarray(times, dtype=np.float64))


def layer(anim: str, **keys) -> dict:
    entry = {"anim": anim, "start": keys.pop("start", 0.0)}
    entry.update(keys.pop("entry", {}))
    return {**keys, "clip": [entry]}


# ---- masks -----------------------------------------------------------------------------------


def test_mask_on_the_child_only_leaves_the_parent_and_moves_the_child_halfway(tmp_path):
    doc = {
        "clip": [{"anim": "base", "start": 0}],
        "layer": [layer("lift", weight=0.5, mask=["spine"], exclude=["head"])],
    }
    pose, states = pose_of(tmp_path, doc)
    np.testing.assert_array_equal(pose.translation[0, 0], [1, 0, 0])  # parent untouched
    np.testing.assert_array_equal(pose.rotation[0, 0], Z30)
    np.testing.assert_allclose(pose.translation[0, 1], [0, 3, 0], atol=1e-15)  # (2 + 4) / 2
    np.testing.assert_allclose(pose.rotation[0, 1], axis_angle([1, 0, 0], 45), atol=1e-15)  # halfway from rest
    np.testing.assert_array_equal(pose.translation[0, 2], [0, 1, 0])  # head: animated by nothing
    np.testing.assert_allclose(states.layers[0][1], [[0.5]])


def test_mask_names_subtrees_and_exclude_wins(tmp_path):
    np.testing.assert_array_equal(subtree_mask(NODES, np.array([1])), [False, True, True])
    np.testing.assert_array_equal(subtree_mask(NODES, np.array([0])), [True, True, True])
    doc = {"clip": [{"anim": "base", "start": 0}], "layer": [layer("lift", mask=["hips"], exclude=["spine"])]}
    timeline = load_timeline_file(write(tmp_path, doc), ASSET)
    np.testing.assert_array_equal(timeline.layers[0].mask, [1.0, 0.0, 0.0])


def test_no_mask_means_every_node_and_unanimated_channels_keep_the_pose_below(tmp_path):
    doc = {"clip": [{"anim": "base", "start": 0}], "layer": [layer("slide")]}
    pose, _ = pose_of(tmp_path, doc)
    np.testing.assert_allclose(pose.translation[0, 0], [1, 0, 0])  # slide at 0.5: (1, 0, 0)
    np.testing.assert_allclose(pose.rotation[0, 0], axis_angle([0, 0, 1], 45), atol=1e-15)
    np.testing.assert_array_equal(pose.translation[0, 1], [0, 2, 0])  # slide has no spine channel: base shows


# ---- additive --------------------------------------------------------------------------------


def test_additive_constant_clip_with_reference_at_first_key_is_the_base_pose(tmp_path):
    base, _ = pose_of(tmp_path, {"clip": [{"anim": "slide", "start": 0}]}, np.linspace(0, 2, 9))
    added, _ = pose_of(
        tmp_path,
        {"clip": [{"anim": "slide", "start": 0}], "layer": [layer("still", mode="additive")]},
        np.linspace(0, 2, 9),
    )
    np.testing.assert_allclose(added.translation, base.translation, atol=1e-15)
    np.testing.assert_allclose(added.rotation, base.rotation, atol=1e-15)
    np.testing.assert_allclose(added.scale, base.scale, atol=1e-15)


def test_additive_adds_translation_and_composes_rotation(tmp_path):
    # slide at 0.5 relative to its first key: +(1, 0, 0) and +45 deg about z, over base's (1, 0, 0), 30 deg.
    doc = {"clip": [{"anim": "base", "start": 0}], "layer": [layer("slide", mode="additive")]}
    pose, _ = pose_of(tmp_path, doc)
    np.testing.assert_allclose(pose.translation[0, 0], [2, 0, 0], atol=1e-15)
    np.testing.assert_allclose(pose.rotation[0, 0], axis_angle([0, 0, 1], 75), atol=1e-15)
    half = {"clip": [{"anim": "base", "start": 0}], "layer": [layer("slide", mode="additive", weight=0.5)]}
    pose, _ = pose_of(tmp_path, half)
    np.testing.assert_allclose(pose.translation[0, 0], [1.5, 0, 0], atol=1e-15)
    np.testing.assert_allclose(pose.rotation[0, 0], axis_angle([0, 0, 1], 52.5), atol=1e-15)
    # reference = 1 s: the delta at 0.5 is -(1, 0, 0) and -45 deg.
    late = {
        "clip": [{"anim": "base", "start": 0}],
        "layer": [layer("slide", mode="additive", entry={"reference": 1.0})],
    }
    pose, _ = pose_of(tmp_path, late)
    np.testing.assert_allclose(pose.translation[0, 0], [0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(pose.rotation[0, 0], axis_angle([0, 0, 1], -15), atol=1e-15)


def test_stacking_order_matters(tmp_path):
    override = layer("lift", mask=["hips"], exclude=["spine"])  # hips translation -> (5, 0, 0)
    additive = layer("slide", mode="additive")  # +(1, 0, 0) at 0.5
    first, _ = pose_of(tmp_path, {"clip": [{"anim": "base", "start": 0}], "layer": [override, additive]})
    second, _ = pose_of(tmp_path, {"clip": [{"anim": "base", "start": 0}], "layer": [additive, override]})
    np.testing.assert_allclose(first.translation[0, 0], [6, 0, 0], atol=1e-15)  # (5) + 1
    np.testing.assert_allclose(second.translation[0, 0], [5, 0, 0], atol=1e-15)  # (1 + 1) overridden by 5


def test_layer_fades_in_from_no_contribution(tmp_path):
    doc = {
        "clip": [{"anim": "base", "start": 0}],
        "layer": [layer("lift", mask=["spine"], start=1.0, entry={"blend": 1.0, "ease": "smoothstep"})],
    }
    pose, states = pose_of(tmp_path, doc, [0.5, 1.25, 2.5])
    # spine y: 2 before the start; smoothstep(0.25) = 0.15625 of the way to 4; 4 after the blend.
    np.testing.assert_allclose(pose.translation[:, 1, 1], [2.0, 2.3125, 4.0])
    np.testing.assert_allclose(states.layers[0][1][:, 0], [0.0, 0.15625, 1.0])


# ---- clip ranges and loop modes ---------------------------------------------------------------

CLIP2 = make_clip([channel(0, "translation", [0, 2], [[0, 0, 0], [2, 0, 0]])], "two", 0)


@pytest.mark.parametrize(
    "entry, times, expected",
    [
        (TimelineEntry(0), [0.5, 2.5, -0.5], [0.5, 0.5, 1.5]),  # section 3: fmod
        (TimelineEntry(0, clip_from=0.5, clip_to=1.5), [0.0, 0.7, 1.2], [0.5, 1.2, 0.7]),
        (
            TimelineEntry(0, start=1.0, clock="restart", clip_from=0.5, clip_to=1.5, loop="once"),
            [0.0, 1.0, 1.5, 2.5, 10.0],
            [0.5, 0.5, 1.0, 1.5, 1.5],
        ),
        (TimelineEntry(0, clip_to=1.0, loop="pingpong"), [0.5, 1.0, 1.5, 2.0, 2.25], [0.5, 1.0, 0.5, 0.0, 0.25]),
        (TimelineEntry(0, clip_to=1.0, loop="pingpong", speed=2.0), [0.75], [0.5]),
    ],
)
def test_clip_times_of_ranges_and_loops(entry, times, expected):
    np.testing.assert_allclose(entry_clip_times(entry, CLIP2, np.array(times)), expected, atol=1e-15)


def test_once_and_pingpong_have_no_jump_at_their_seams():
    nodes = make_nodes([-1])
    times = np.arange(0.0, 6.0, 1e-3)

    def x_over_time(loop: str) -> np.ndarray:
        timeline = Timeline((TimelineEntry(0, loop=loop),), clips=(CLIP2,))
        return evaluate_timeline(timeline, nodes, times)[0].translation[:, 0, 0]

    assert np.abs(np.diff(x_over_time("repeat"))).max() > 1.9  # the check can fail: repeat jumps 2 -> 0
    once, pingpong = x_over_time("once"), x_over_time("pingpong")
    for x in (once, pingpong):
        assert np.abs(np.diff(x)).max() < 1.01e-3  # 1 unit/s x 1 ms: continuous through the seams
    at = np.searchsorted(times, [2.0, 4.0])
    np.testing.assert_allclose(once[at], [2.0, 2.0])  # holds the last pose
    np.testing.assert_allclose(pingpong[at], [2.0, 0.0], atol=1e-9)  # turns at the end, back at the start
    np.testing.assert_allclose(pingpong[at + 500], [1.5, 0.5], atol=1e-9)


def test_timeline_length_follows_ranges_and_pingpong():
    asset = make_asset(make_nodes([-1]), (CLIP2,))
    one = Timeline((TimelineEntry(0, clip_from=0.5, clip_to=1.5, speed=2.0),), clips=(CLIP2,))
    assert timeline_length(asset, one) == pytest.approx(0.5)
    assert timeline_length(asset, replace(one, entries=(replace(one.entries[0], loop="pingpong"),))) == 1.0
    two = Timeline((TimelineEntry(0), TimelineEntry(0, start=3.0, clip_to=1.0)), clips=(CLIP2,))
    assert timeline_length(asset, two) == 4.0


# ---- root motion -------------------------------------------------------------------------------
#
#   node 0 "Armature" (scale 0.5, not a joint) -> node 1 "hips" (joint) -> node 2 "foot" (joint, y -1)
#   walk (1 s): hips translation (0, 2, 0) -> (4, 3, 6) -> (8, 2, 12) at t = 0, 0.5, 1

ARMATURE = replace(
    make_nodes([-1, 0, 1], translation=[[0, 0, 0], [0, 2, 0], [0, -1, 0]], scale=[[0.5] * 3, [1] * 3, [1] * 3]),
    names=("Armature", "hips", "foot"),
)
WALK = make_clip(
    [
        channel(1, "translation", [0, 0.5, 1], [[0, 2, 0], [4, 3, 6], [8, 2, 12]]),
        channel(0, "translation", [0, 1], [[0, 0, 0], [0, 0, 0]]),
    ],
    "walk",
    0,
)


def test_without_skinned_vertices_the_root_joint_is_the_figures_top_joint():
    assert body_joint(make_asset(ARMATURE, (WALK,), skins=[make_skin([1, 2])])) == 1  # the Armature is no joint
    assert body_joint(make_asset(ARMATURE, (WALK,), skins=[make_skin([2])])) == 2
    assert body_joint(make_asset(ARMATURE, (WALK,))) is None  # no skin: nothing to hold


def test_in_place_removes_horizontal_travel_exactly_and_keeps_vertical_motion():
    asset = make_asset(ARMATURE, (WALK,), skins=[make_skin([1, 2])])
    times = np.array([0.0, 0.25, 0.5, 0.75])
    keep = Timeline((TimelineEntry(0),), clips=(WALK,))
    world_keep, _, _ = world_poses(asset, keep, times)
    world, _, _ = world_poses(asset, replace(keep, root_motion="in-place"), times)
    # hips world = 0.5 * local: travel (0.5 * (8 t, ., 12 t)) is gone, bounce 0.5 * (2 + 2 t) kept.
    np.testing.assert_allclose(world[:, 1, :3, 3], [[0, 1, 0], [0, 1.25, 0], [0, 1.5, 0], [0, 1.25, 0]], atol=1e-15)
    np.testing.assert_allclose(world[:, 2, :3, 3], world[:, 1, :3, 3] + [0, -0.5, 0], atol=1e-15)  # foot follows
    np.testing.assert_array_equal(world[:, 1, 1, 3], world_keep[:, 1, 1, 3])
    np.testing.assert_array_equal(world[:, 0], world_keep[:, 0])  # above the root: untouched
    np.testing.assert_array_equal(world[:, :, :3, :3], world_keep[:, :, :3, :3])


# ---- errors ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "doc, message",
    [
        ({"layer": [layer("lift")]}, "expected a list of 'clip' tables"),
        (
            {"clip": [{"anim": "base", "start": 0}], "layer": [layer("lift", mask=["spin"])]},
            r"layer\[0\].mask: no node named 'spin' in rig.glb. Did you mean 'spine'",
        ),
        (
            {"clip": [{"anim": "base", "start": 0}], "layer": [layer("lift", exclude=["Head"])]},
            "no node named 'Head'.*'head'",
        ),
        (
            {"clip": [{"anim": "base", "start": 0}], "layer": [layer("lift", mask="spine")]},
            "must be a list of joint names",
        ),
        ({"clip": [{"anim": "base", "start": 0}], "layer": [layer("lift", mode="multiply")]}, "mode must be one of"),
        (
            {"clip": [{"anim": "base", "start": 0}], "layer": [layer("lift", weight=1.5)]},
            "weight must be a number from 0 to 1",
        ),
        (
            {"clip": [{"anim": "base", "start": 0}], "layer": [layer("lift", entry={"reference": 0})]},
            "unknown key\\(s\\) 'reference'",
        ),
        (
            {
                "clip": [{"anim": "base", "start": 0}],
                "layer": [layer("slide", mode="additive", entry={"reference": 3})],
            },
            "reference = 3.0 is outside the clip",
        ),
        (
            {"clip": [{"anim": "base", "start": 0}], "layer": [{"name": "empty"}]},
            r"layer\[0\].clip must be a non-empty list",
        ),
        ({"clip": [{"anim": "base", "start": 0}], "layer": [layer("lift", blend=1)]}, "unknown key\\(s\\) 'blend'"),
        ({"clip": [{"anim": "base", "start": 0, "from": 0.8, "to": 0.2}]}, "0 <= from <= to <= 1"),
        ({"clip": [{"anim": "base", "start": 0, "to": 2}]}, "0 <= from <= to <= 1"),
        ({"clip": [{"anim": "base", "start": 0, "loop": "bounce"}]}, "loop must be one of repeat, once, pingpong"),
        (
            {"clip": [{"anim": "base", "start": 0}], "root_motion": "inplace"},
            "root_motion must be one of keep, in-place",
        ),
    ],
)
def test_layer_errors(tmp_path, doc, message):
    with pytest.raises(TimelineError, match=message):
        load_timeline_file(write(tmp_path, doc), ASSET)


def test_deeply_nested_files_are_refused_without_recursion_error(tmp_path):
    deep_json = tmp_path / "deep.json"
    deep_json.write_text('{"clip": ' + "[" * 100_000 + "]" * 100_000 + "}")
    with pytest.raises(TimelineError, match="nested too deeply"):
        load_timeline_file(str(deep_json), ASSET)
    deep_toml = tmp_path / "deep.toml"
    deep_toml.write_text("clip = " + "[" * 100_000 + "]" * 100_000 + "\n")
    with pytest.raises(TimelineError, match="nested too deeply"):
        load_timeline_file(str(deep_toml), ASSET)
    moderate = tmp_path / "moderate.json"  # parses, but deeper than any timeline needs
    moderate.write_text(json.dumps({"clip": [{"anim": "base", "start": 0, "x": [[[[[[[[1]]]]]]]]}]}))
    with pytest.raises(TimelineError, match="nested too deeply"):
        load_timeline_file(str(moderate), ASSET)


def test_layers_in_toml_with_every_key(tmp_path):
    (tmp_path / "t.toml").write_text(
        'root_motion = "in-place"\n[[clip]]\nanim = "base"\nstart = 0\n'
        '[[layer]]\nname = "upper"\nmode = "additive"\nweight = 0.25\nmask = ["spine"]\n'
        '[[layer.clip]]\nanim = "slide"\nstart = 1\nblend = 0.5\nease = "smoothstep"\nclock = "restart"\n'
        'speed = 2\nfrom = 0.25\nto = 0.75\nloop = "pingpong"\nreference = 0.5\n'
    )
    timeline = load_timeline_file(str(tmp_path / "t.toml"), ASSET)
    assert timeline.root_motion == "in-place"
    (upper,) = timeline.layers
    assert (upper.name, upper.mode, upper.weight) == ("upper", "additive", 0.25)
    np.testing.assert_array_equal(upper.mask, [0, 1, 1])
    assert upper.entries == (TimelineEntry(2, 1.0, 0.5, "smoothstep", "restart", 2.0, 0.25, 0.75, "pingpong", 0.5),)


def test_layer_of_a_hand_built_timeline_equals_the_file_form(tmp_path):
    doc = {"clip": [{"anim": "base", "start": 0}], "layer": [layer("lift", weight=0.5, mask=["spine"])]}
    from_file, _ = pose_of(tmp_path, doc, [0.25])
    built = Timeline((TimelineEntry(0),), (Layer((TimelineEntry(1),), np.array([0.0, 1.0, 1.0]), weight=0.5),), CLIPS)
    by_hand, _ = evaluate_timeline(built, NODES, np.array([0.25]))
    np.testing.assert_array_equal(local_to_model(NODES, by_hand), local_to_model(NODES, from_file))


def test_masked_layers_mix_only_the_morph_weights_of_masked_nodes():
    # node 0 has no targets; node 1 has 2 (columns 0, 1), node 2 has 1 (column 2); rest weights 0.
    nodes = make_nodes([-1, 0, 1], weight_counts=[0, 2, 1])
    base = make_clip([constant(1, "weights", [0.2, 0.4]), constant(2, "weights", [0.6])], "base", 0)
    smile = make_clip([constant(1, "weights", [1.0, 1.0]), constant(2, "weights", [1.0])], "smile", 1)
    mask = subtree_mask(nodes, np.array([2])).astype(np.float64)
    for mode, expected in (("override", [0.2, 0.4, 0.8]), ("additive", [0.2, 0.4, 0.6])):
        timeline = Timeline((TimelineEntry(0),), (Layer((TimelineEntry(1),), mask, mode, weight=0.5),), (base, smile))
        pose, _ = evaluate_timeline(timeline, nodes, np.array([0.5]))
        # additive: smile is constant, so its delta from its first key is 0
        np.testing.assert_allclose(pose.weights[0], expected, atol=1e-15)
    ramp = make_clip([channel(2, "weights", [0, 1], [[0.0], [1.0]])], "ramp", 1)
    timeline = Timeline((TimelineEntry(0),), (Layer((TimelineEntry(1),), mask, "additive", weight=0.5),), (base, ramp))
    pose, _ = evaluate_timeline(timeline, nodes, np.array([0.5]))
    np.testing.assert_allclose(pose.weights[0], [0.2, 0.4, 0.6 + 0.5 * 0.5], atol=1e-15)
