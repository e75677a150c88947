"""Retargeting (DESIGN.md 4c) on rigs made in code: a T-pose rig's motion on an A-pose rig with
other joint axes, bone lengths, facing and units, every mapped bone pointing where the source's
points; the hips scaled by the leg ratio; a rig onto itself unchanged; how the timeline, the
command line and map files choose and feed it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fixtures import builders
from fixtures.humanoids import CMU, MIXAMO, humanoid, humanoid_bvh, random_rotations, rest_positions
from skinrender.anim import local_to_model, rest_pose, sample_clip
from skinrender.anim.timeline import evaluate_timeline
from skinrender.errors import TimelineError
from skinrender.gltf import load_asset
from skinrender.maths import quat
from skinrender.posing import resolve_timeline, world_poses

TIMES = np.array([0.0, 0.4, 0.8, 1.2, 1.6])
# Bones whose direction a test checks: (role, the next role down its chain), all mapped in both rigs.
BONES = [
    ("hips", "spine"),
    ("spine", "chest"),
    ("chest", "neck"),
    ("neck", "head"),
    *[
        (side + a, side + b)
        for side in ("left", "right")
        for a, b in (
            ("Shoulder", "UpperArm"),
            ("UpperArm", "LowerArm"),
            ("LowerArm", "Hand"),
            ("UpperLeg", "LowerLeg"),
            ("LowerLeg", "Foot"),
            ("Foot", "Toes"),
        )
    ],
]


def _turns(seed: int, roles, degrees: float) -> dict:
    """Keys of random local rotations (the first key is the rest pose) for ``roles``."""
    rng = np.random.default_rng(seed)
    out = {}
    for role in roles:
        axis = rng.normal(size=(len(TIMES), 3))
        angle = np.radians(rng.uniform(-degrees, degrees, size=len(TIMES)))
        angle[0] = 0.0
        axis /= np.linalg.norm(axis, axis=1, keepdims=True)
        out[(role, "rotation")] = np.concatenate([axis * np.sin(angle / 2)[:, None], np.cos(angle / 2)[:, None]], 1)
    return out


def _dance() -> dict:
    """The source's clip: every role turns, the hips bounce and travel (first key: rest)."""
    channels = _turns(1, [r for r in MIXAMO if r != "hips"], 50.0)
    channels |= _turns(2, ["hips"], 30.0)
    hips = rest_positions()["hips"]
    channels[("hips", "translation")] = hips + np.array(
        [[0, 0, 0], [0.1, -0.05, 0.2], [0.3, 0.05, 0.4], [0.2, -0.1, 0.7], [0.0, 0.0, 1.0]]
    )
    wave = _turns(4, ["leftUpperArm", "leftLowerArm", "leftHand", "rightUpperArm"], 70.0)
    return {"dance": (TIMES, channels), "wave": (TIMES, wave)}


@pytest.fixture(scope="module")
def rigs(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("rigs")
    t_pose = humanoid(MIXAMO, clips=_dance())
    a_pose = humanoid(
        CMU,  # another naming convention, too
        positions=rest_positions(legs=1.3, arms=0.8, a_pose_degrees=40.0),
        axes=random_rotations(7),
        facing=90.0,
        scale=0.01,
    )
    gentle = _turns(3, ["spine", "chest", "neck", "head", "leftUpperArm", "rightLowerArm", "leftLowerLeg"], 40.0)
    lift = rest_positions()["hips"] + np.array([[0, 0, 0], [0, 0.1, 0], [0, 0.2, 0.0], [0, 0.05, 0], [0, 0, 0]])
    gentle[("hips", "translation")] = lift
    selfish = humanoid(MIXAMO, axes=random_rotations(11), clips={"gentle": (TIMES, gentle)})
    return {
        "t_pose": builders.save(t_pose, folder, "t_pose"),
        "a_pose": builders.save(a_pose, folder, "a_pose"),
        "selfish": builders.save(selfish, folder, "selfish"),
    }


def _positions(asset, clip, times) -> np.ndarray:
    return local_to_model(asset.nodes, sample_clip(clip, asset.nodes, times))[..., :3, 3]


def _role_nodes(asset, names) -> dict[str, int]:
    return {role: asset.nodes.names.index(name) for role, name in names.items()}


def _retargeted(target_path: Path, source_path: Path, clip: str, **options):
    target = load_asset(str(target_path))
    timeline = resolve_timeline(target, f"{source_path}:{clip}", **options)
    return target, timeline.clips[timeline.entries[0].clip], timeline


def test_every_mapped_bone_points_where_the_source_bone_points(rigs):
    source = load_asset(str(rigs["t_pose"]))
    target, clip, _ = _retargeted(rigs["a_pose"], rigs["t_pose"], "dance")
    assert clip.name.endswith(":dance") and {c.interpolation for c in clip.channels} == {"LINEAR"}
    assert np.array_equal(clip.channels[0].times, TIMES.astype(np.float32))  # keyed at the source's keys
    p_s = _positions(source, source.clips[0], TIMES)
    p_g = _positions(target, clip, TIMES)
    s, g = _role_nodes(source, MIXAMO), _role_nodes(target, CMU)
    turn = np.array([0.0, np.sin(np.pi / 4), 0.0, np.cos(np.pi / 4)])  # the target faces +X: Y is 90 deg
    for a, b in BONES:
        d_s = p_s[:, s[b]] - p_s[:, s[a]]
        d_g = p_g[:, g[b]] - p_g[:, g[a]]
        expected = quat.rotate(turn, d_s / np.linalg.norm(d_s, axis=1, keepdims=True))
        np.testing.assert_allclose(d_g / np.linalg.norm(d_g, axis=1, keepdims=True), expected, atol=1e-5, err_msg=a)
    # The target keeps its own bone lengths.
    rest = local_to_model(target.nodes, rest_pose(target.nodes, 1))[0, :, :3, 3]
    for a, b in BONES:
        np.testing.assert_allclose(
            np.linalg.norm(p_g[:, g[b]] - p_g[:, g[a]], axis=1), np.linalg.norm(rest[g[b]] - rest[g[a]]), rtol=1e-5
        )


def test_the_hips_height_scales_by_the_leg_ratio_and_travel_turns_with_the_facing(rigs):
    source = load_asset(str(rigs["t_pose"]))
    target, clip, _ = _retargeted(rigs["a_pose"], rigs["t_pose"], "dance")
    s, g = _role_nodes(source, MIXAMO), _role_nodes(target, CMU)
    feet = ["leftFoot", "rightFoot", "leftToes", "rightToes"]
    p_s = _positions(source, source.clips[0], TIMES)
    p_g = _positions(target, clip, TIMES)
    # Independently: the rigs as built stand with their toes at 0; hips at 0.1 + 0.9 * legs.
    k = (0.1 + 0.9 * 1.3 - 0.0) / (0.1 + 0.9 - 0.0)
    ground_s = p_s[:, [s[f] for f in feet], 1].min()
    np.testing.assert_allclose(p_g[:, g["hips"], 1], 0.0 + k * (p_s[:, s["hips"], 1] - ground_s), atol=1e-5)
    # Travel: source +z becomes target +x (it faces +x), scaled by k, from where the target stands.
    travel = p_s[:, s["hips"]] - p_s[0, s["hips"]]
    np.testing.assert_allclose(p_g[:, g["hips"], 0], k * travel[:, 2], atol=1e-5)
    np.testing.assert_allclose(p_g[:, g["hips"], 2], -k * travel[:, 0], atol=1e-5)


def test_a_rig_retargeted_onto_itself_is_unchanged(rigs):
    asset = load_asset(str(rigs["selfish"]))
    # names would also match it; a map file forces retargeting
    mapping = rigs["selfish"].parent / "identity.toml"
    mapping.write_text('[roles]\nhips = "mixamorig:Hips"\n')
    _, clip, _ = _retargeted(rigs["selfish"], rigs["selfish"], "gentle", retarget=str(mapping))
    assert clip is not asset.clips[0] and len(clip.channels) == len(MIXAMO) + 1
    want = local_to_model(asset.nodes, sample_clip(asset.clips[0], asset.nodes, TIMES))
    got = local_to_model(asset.nodes, sample_clip(clip, asset.nodes, TIMES))
    np.testing.assert_allclose(got, want, atol=1e-5)


def test_auto_plays_the_same_rig_by_name_and_names_forces_name_matching(rigs, tmp_path):
    # Another file of the same rig (same rest orientations): auto matches by name, as before.
    twin = builders.save(humanoid(MIXAMO, clips=_dance()), tmp_path, "twin")
    _, clip, _ = _retargeted(rigs["t_pose"], twin, "dance")
    source = load_asset(str(twin))
    assert [(c.node, c.path) for c in clip.channels] == [(c.node, c.path) for c in source.clips[0].channels]
    assert all(np.array_equal(a.values, b.values) for a, b in zip(clip.channels, source.clips[0].channels))
    # Another rig: auto retargets; names keeps the channels as they are (and warns of the rest poses).
    _, by_name, named = _retargeted(rigs["selfish"], rigs["t_pose"], "dance", retarget="names")
    assert all(np.array_equal(a.values, b.values) for a, b in zip(by_name.channels, source.clips[0].channels))
    assert any("not retargeted" in w for w in named.warnings)
    _, retargeted, _ = _retargeted(rigs["selfish"], rigs["t_pose"], "dance")
    assert not np.allclose(retargeted.channels[1].values, by_name.channels[1].values)


def test_a_missing_required_role_is_an_error_naming_it_and_the_map_fix(rigs, tmp_path):
    handless = {role: name for role, name in MIXAMO.items() if role != "leftHand"}
    path = builders.save(humanoid(handless, axes=random_rotations(5)), tmp_path, "handless")
    target = load_asset(str(path))
    with pytest.raises(
        TimelineError, match=r"handless.glb: cannot retarget .*required role\(s\) leftHand;.*\[roles\] leftHand = "
    ):
        resolve_timeline(target, f"{rigs['t_pose']}:dance")
    # From the command line: exit 2, the role named, no traceback.
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "skinrender",
            "pose",
            str(path),
            "--anim",
            f"{rigs['t_pose']}:dance",
            "--time",
            "0",
            "--out",
            str(tmp_path / "p.npz"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 2, run.stderr
    assert "leftHand" in run.stderr and "--retarget MAP.toml" in run.stderr and "Traceback" not in run.stderr


def test_a_map_file_gives_roles_the_names_do_not(rigs, tmp_path):
    odd = {role: f"bone{i:02d}" for i, role in enumerate(MIXAMO)}
    path = builders.save(humanoid(odd, axes=random_rotations(9)), tmp_path, "odd")
    target = load_asset(str(path))
    # Not a humanoid by its names: auto matches by name, and no name matches.
    with pytest.raises(TimelineError, match="animates no node"):
        resolve_timeline(target, f"{rigs['t_pose']}:dance")
    mapping = tmp_path / "map.toml"
    mapping.write_text("[roles]\n" + "".join(f'{role} = "{name}"\n' for role, name in odd.items()))
    timeline = resolve_timeline(target, f"{rigs['t_pose']}:dance", retarget=str(mapping))
    clip = timeline.clips[timeline.entries[0].clip]
    assert {target.nodes.names[c.node] for c in clip.channels} == set(odd.values())
    # Bad maps: an unknown role, a joint that neither rig has; each named, exit 2.
    for text, named in (('[roles]\nleftElbow = "bone03"\n', "'leftElbow'"), ('[roles]\nhips = "Pelvis"\n', "'Pelvis'")):
        mapping.write_text(text)
        with pytest.raises(TimelineError, match=named):
            resolve_timeline(target, f"{rigs['t_pose']}:dance", retarget=str(mapping))


def test_a_retargeted_clip_plays_in_a_masked_layer_with_root_motion_in_place(rigs, tmp_path):
    timeline_file = tmp_path / "layered.toml"
    timeline_file.write_text(
        f"""root_motion = "in-place"
[[clip]]
anim = "dance"
file = "{rigs["t_pose"]}"

[[layer]]
mask = ["LeftArm"]
[[layer.clip]]
anim = "wave"
file = "{rigs["t_pose"]}"
"""
    )
    target = load_asset(str(rigs["a_pose"]))
    timeline = resolve_timeline(target, str(timeline_file))
    base, layer = (timeline.clips[e.clip] for e in (timeline.entries[0], timeline.layers[0].entries[0]))
    assert base.name.endswith(":dance") and layer.name.endswith(":wave")
    world, _, _ = world_poses(target, timeline, TIMES)
    g = _role_nodes(target, CMU)
    # In place: the hips' x and z stay where they stand at the first key; their height moves.
    hips = world[:, g["hips"], :3, 3]
    np.testing.assert_allclose(hips[:, [0, 2]], np.broadcast_to(hips[0, [0, 2]], (len(TIMES), 2)), atol=1e-6)
    assert np.ptp(hips[:, 1]) > 0.05
    # The mask, by the target's joint names: the retargeted wave owns the left arm's subtree; the
    # right arm, which the wave also moves, stays the retargeted dance.
    pose, _ = evaluate_timeline(timeline, target.nodes, TIMES)
    sampled = sample_clip(layer, target.nodes, TIMES)
    for role in ("leftUpperArm", "leftLowerArm", "leftHand"):
        np.testing.assert_allclose(
            np.abs(quat.dot(pose.rotation[:, g[role]], sampled.rotation[:, g[role]])), 1.0, atol=1e-9
        )
    retargeted = sample_clip(base, target.nodes, TIMES)
    np.testing.assert_allclose(
        np.abs(quat.dot(pose.rotation[:, g["rightUpperArm"]], retargeted.rotation[:, g["rightUpperArm"]])),
        1.0,
        atol=1e-9,
    )


def test_the_quaternion_pose_of_a_uniformly_scaled_rig_equals_its_world_matrices(rigs):
    from skinrender.anim.retarget import _posed, world_rotations

    asset = load_asset(str(rigs["a_pose"]))  # an armature at scale 0.01, joints with other axes
    pose = rest_pose(asset.nodes, len(TIMES))
    rng = np.random.default_rng(0)
    q = rng.normal(size=pose.rotation.shape)
    pose.rotation[:] = q / np.linalg.norm(q, axis=-1, keepdims=True)
    pose.translation[:] += rng.normal(size=pose.translation.shape)
    every = np.arange(asset.nodes.count)
    rotation, position = _posed(asset.nodes, pose, every)
    world = local_to_model(asset.nodes, pose)
    np.testing.assert_allclose(position, world[..., :3, 3], atol=1e-9)
    np.testing.assert_allclose(np.abs(quat.dot(rotation, world_rotations(world))), 1.0, atol=1e-9)
    pose.scale[:, 2, 0] *= 2.0  # not uniform: the matrices' path, the same numbers
    rotation, position = _posed(asset.nodes, pose, every)
    world = local_to_model(asset.nodes, pose)
    np.testing.assert_allclose(position, world[..., :3, 3], atol=1e-12)


def test_a_manifest_reads_retarget_with_a_map_relative_to_it(rigs, tmp_path):
    from skinrender.batch.manifest import load_manifest

    (tmp_path / "maps").mkdir()
    (tmp_path / "maps" / "roles.toml").write_text('[roles]\nhips = "Hips"\n')
    (tmp_path / "maps" / "bad.toml").write_text('[roles]\nhipz = "Hips"\n')
    manifest = tmp_path / "batch.toml"
    (tmp_path / "show.toml").write_text(f'[[clip]]\nanim = "dance"\nfile = "{rigs["t_pose"]}"\n')
    manifest.write_text(
        f"""
[defaults]
model = "{rigs["a_pose"]}"
timeline = "show.toml"
[[job]]
retarget = "maps/roles.toml"
out = "good.mp4"
[[job]]
retarget = "maps/bad.toml"
out = "bad.mp4"
"""
    )
    good, bad = load_manifest(str(manifest))
    assert good.render.retarget == str(tmp_path / "maps" / "roles.toml") and good.error is None
    assert bad.error is not None and "'hipz'" in bad.error and "not humanoid role" in bad.error


def test_a_rig_whose_hips_do_not_rest_above_its_feet_cannot_be_retargeted_onto(rigs, tmp_path):
    upside_down = {role: p * [1.0, -1.0, 1.0] for role, p in rest_positions().items()}
    path = builders.save(humanoid(MIXAMO, positions=upside_down, axes=random_rotations(3)), tmp_path, "flipped")
    with pytest.raises(TimelineError, match="cannot retarget .* hips do not rest above its feet"):
        resolve_timeline(load_asset(str(path)), f"{rigs['t_pose']}:dance")


def test_retargeted_clips_blend_and_take_from_to_and_loop_modes_like_any_clip(rigs, tmp_path):
    timeline_file = tmp_path / "show.toml"
    timeline_file.write_text(
        f"""[[clip]]
anim = "dance"
file = "{rigs["t_pose"]}"
from = 0.4
to = 1.2
loop = "pingpong"

[[clip]]
anim = "wave"
file = "{rigs["t_pose"]}"
start = 2.0
blend = 0.5
"""
    )
    target = load_asset(str(rigs["a_pose"]))
    timeline = resolve_timeline(target, str(timeline_file))
    dance, wave = (timeline.clips[e.clip] for e in timeline.entries)
    pose, _ = evaluate_timeline(timeline, target.nodes, np.array([0.5, 1.1, 3.0]))
    # pingpong over 0.4 .. 1.2: t = 0.5 plays 0.9, t = 1.1 plays 1.2 - 0.3 = 0.9 on the way back
    expected = sample_clip(dance, target.nodes, np.array([0.9, 0.9]))
    np.testing.assert_allclose(np.abs(quat.dot(pose.rotation[:2], expected.rotation)), 1.0, atol=1e-9)
    # after the blend the wave alone (its clip time: fmod(3.0, 1.6) = 1.4)
    alone = sample_clip(wave, target.nodes, np.array([1.4]))
    np.testing.assert_allclose(np.abs(quat.dot(pose.rotation[2:], alone.rotation)), 1.0, atol=1e-9)


def test_a_z_up_bvh_clip_in_centimetres_is_stood_on_y_and_retargeted(rigs, tmp_path):
    from skinrender.bvh import load_bvh
    from skinrender.limits import Limits

    frames = np.arange(6) * 0.2
    path = tmp_path / "zup.bvh"
    path.write_text(humanoid_bvh(CMU, frames))
    source = load_bvh(str(path), Limits())
    target = load_asset(str(rigs["a_pose"]))
    timeline = resolve_timeline(target, str(path))  # auto: a BVH clip is retargeted
    clip = timeline.clips[timeline.entries[0].clip]
    assert clip.name == f"{path}:zup" and len(clip.channels) == len(CMU) + 1
    p_s = _positions(source, source.clips[0], frames)
    p_g = _positions(target, clip, frames)
    s, g = _role_nodes(source, CMU), _role_nodes(target, CMU)
    z_to_y = np.array([-np.sin(np.pi / 4), 0.0, 0.0, np.cos(np.pi / 4)])  # -90 deg about X: +Z onto +Y
    turn = np.array([0.0, np.sin(np.pi / 4), 0.0, np.cos(np.pi / 4)])  # the target faces +X
    for a, b in BONES:
        d_s = quat.rotate(turn, quat.rotate(z_to_y, p_s[:, s[b]] - p_s[:, s[a]]))
        d_g = p_g[:, g[b]] - p_g[:, g[a]]
        np.testing.assert_allclose(
            d_g / np.linalg.norm(d_g, axis=1, keepdims=True),
            d_s / np.linalg.norm(d_s, axis=1, keepdims=True),
            atol=1e-5,
            err_msg=a,
        )
    # Centimetres need no setting: the hips' height over the lowest foot scales by the leg ratio.
    k = (0.1 + 0.9 * 1.3) / ((0.1 + 0.9) * 100.0)
    feet = [s[r] for r in ("leftFoot", "rightFoot", "leftToes", "rightToes")]
    ground_s = p_s[:, feet, 2].min()  # the file's up is z
    np.testing.assert_allclose(p_g[:, g["hips"], 1], k * (p_s[:, s["hips"], 2] - ground_s), atol=1e-5)
    # names plays the channels as they are (and finds the CMU names), no retargeting
    named = resolve_timeline(target, str(path), retarget="names")
    assert len(named.clips[named.entries[0].clip].channels) == len(source.clips[0].channels)


def test_source_up_overrides_the_up_found_and_is_checked(rigs, tmp_path):
    path = tmp_path / "zup.bvh"
    path.write_text(humanoid_bvh(CMU, np.arange(6) * 0.2))
    target = load_asset(str(rigs["a_pose"]))

    def clip_of(timeline):
        return timeline.clips[timeline.entries[0].clip]

    found = clip_of(resolve_timeline(target, str(path)))
    given = clip_of(resolve_timeline(target, str(path), source_up="+z"))  # what the file is: the same clip
    for a, b in zip(found.channels, given.channels):
        np.testing.assert_allclose(a.values, b.values, atol=1e-12)
    with pytest.raises(TimelineError, match="hips do not rest above its feet"):  # -z stands it on its head
        resolve_timeline(target, str(path), source_up="-z")
    # The entry key, per entry; a bad axis is an error naming it.
    timeline_file = tmp_path / "up.toml"
    timeline_file.write_text(f'[[clip]]\nfile = "{path}"\nsource_up = "+z"\n')
    entry = clip_of(resolve_timeline(target, str(timeline_file)))
    np.testing.assert_allclose(entry.channels[3].values, found.channels[3].values, atol=1e-12)
    timeline_file.write_text(f'[[clip]]\nfile = "{path}"\nsource_up = "up"\n')
    with pytest.raises(TimelineError, match=r"source_up must be one of \+x, -x, \+y, -y, \+z, -z, got 'up'"):
        resolve_timeline(target, str(timeline_file))
