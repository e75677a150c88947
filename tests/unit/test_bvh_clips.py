"""A BVH file as a clip (``--anim walk.bvh``, ``file = "walk.bvh"``, manifests' ``anim =
"mocap/*.bvh"``) and as the model (``pose walk.bvh``, ``info walk.bvh``), DESIGN 4c."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from fixtures import builders
from fixtures.bvh_files import STRIP_BEND, ZUP_FIGURE, write_bvh
from skinrender.batch.manifest import load_manifest
from skinrender.cli import main
from skinrender.errors import OptionError, TimelineError
from skinrender.gltf import Limits, load_asset
from skinrender.loading import load_model
from skinrender.posing import resolve_timeline, world_poses
from skinrender.timeline_spec import timeline_from_option
from tests.unit.test_bvh_parse import SEVERAL_ROOTS, expected_world

TIMES = np.linspace(0.0, 0.95, 20)  # inside the 1 s clip: fmod wraps at its end


@pytest.fixture
def strip(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # on the command line, relative to the current folder
    write_bvh(tmp_path, "mocap/bend.bvh", STRIP_BEND)
    return load_asset(str(builders.save(builders.two_bone_strip(), tmp_path, "strip", "glb")))


@pytest.mark.parametrize("spec", ["mocap/bend.bvh", "mocap/bend.bvh:0", "mocap/bend.bvh:#0", "mocap/bend.bvh:bend"])
def test_a_bvh_clip_plays_on_a_rig_with_its_joint_names_as_the_same_clip_in_glb(strip, spec):
    embedded = world_poses(strip, resolve_timeline(strip, "bend"), TIMES)[0]
    timeline = resolve_timeline(strip, spec)
    assert timeline.warnings == ()  # every channel found its joint, resting as in the glTF rig
    assert [timeline.clips[e.clip].name for e in timeline.entries] == ["mocap/bend.bvh:bend"]
    np.testing.assert_allclose(world_poses(strip, timeline, TIMES)[0], embedded, atol=1e-6)


def test_a_bvh_clip_blends_in_the_shorthand_and_a_path_may_hold_commas(strip, tmp_path):
    write_bvh(tmp_path, "odd, name@1/bend.bvh", STRIP_BEND)
    whole = timeline_from_option("odd, name@1/bend.bvh", strip)  # the whole value is the path
    embedded = world_poses(strip, resolve_timeline(strip, "bend"), TIMES)[0]
    np.testing.assert_allclose(world_poses(strip, whole, TIMES)[0], embedded, atol=1e-6)
    mixed = resolve_timeline(strip, "bend@0, mocap/bend.bvh@0.5+0.25")
    assert [e.start for e in mixed.entries] == [0.0, 0.5]
    np.testing.assert_allclose(world_poses(strip, mixed, TIMES)[0], embedded, atol=1e-6)  # a blend of equal poses


def test_a_bvh_file_has_one_clip(strip):
    with pytest.raises(
        TimelineError,
        match=r"mocap/bend.bvh: a BVH file holds one motion, so name it mocap/bend.bvh or mocap/bend.bvh:0 \(got '1'\)",
    ):
        resolve_timeline(strip, "mocap/bend.bvh:1")


def test_file_key_names_a_bvh_file_without_anim_in_clips_and_layers(strip, tmp_path):
    (tmp_path / "mocap" / "t.toml").write_text(
        '[[clip]]\nanim = "bend"\n[[layer]]\nmask = ["tip"]\n[[layer.clip]]\nfile = "bend.bvh"\n'
    )
    embedded = world_poses(strip, resolve_timeline(strip, "bend"), TIMES)[0]
    timeline = resolve_timeline(strip, "mocap/t.toml")
    np.testing.assert_allclose(world_poses(strip, timeline, TIMES)[0], embedded, atol=1e-6)
    (tmp_path / "mocap" / "u.json").write_text(json.dumps({"clip": [{"file": "bend.bvh", "start": 0}]}))
    timeline = resolve_timeline(strip, "mocap/u.json")
    np.testing.assert_allclose(world_poses(strip, timeline, TIMES)[0], embedded, atol=1e-6)


def test_a_manifest_crosses_a_glob_of_characters_with_a_glob_of_motions(tmp_path):
    (tmp_path / "chars").mkdir()
    for name in ("a", "b"):
        builders.save(builders.two_bone_strip(), tmp_path / "chars", name, "glb")
    write_bvh(tmp_path, "mocap/bend.bvh", STRIP_BEND)
    write_bvh(tmp_path, "mocap/walk.bvh", STRIP_BEND.replace("0 0 0 0\n1 0 0 90", "0 0 0 0\n2 0 0 45"))
    write_bvh(tmp_path, "mocap/other.bvh", ZUP_FIGURE)  # no joint of the strip: that job alone fails
    manifest = tmp_path / "batch.toml"
    manifest.write_text('[[job]]\nmodel = "chars/*.glb"\nanim = "mocap/*.bvh"\nout = "out/{model}-{anim}.mp4"\n')
    jobs = load_manifest(str(manifest))
    assert [(os.path.basename(j.output or ""), j.error is None) for j in jobs] == [
        ("a-bend.mp4", True),
        ("a-other.mp4", False),
        ("a-walk.mp4", True),
        ("b-bend.mp4", True),
        ("b-other.mp4", False),
        ("b-walk.mp4", True),
    ]
    assert "animates no node" in (jobs[1].error or "")
    walk = jobs[2].render
    assert walk is not None and walk.timeline == str(tmp_path / "mocap" / "walk.bvh")
    assert jobs[2].frame_count == 30  # one pass of the 1 s motion at the default 30 fps
    manifest.write_text('[[job]]\nmodel = "chars/a.glb"\nanim = "mocap/*.bhv.bvh"\nout = "{anim}.mp4"\n')
    with pytest.raises(OptionError, match=r"key 'anim': 'mocap/\*.bhv.bvh' matches no files"):
        load_manifest(str(manifest))


def test_pose_of_a_bvh_model_writes_its_joints_as_nodes(tmp_path, capsys):
    path = write_bvh(tmp_path, "roots.bvh", SEVERAL_ROOTS.replace("\r\n", "\n"))
    out = tmp_path / "pose.json"
    assert main(["pose", str(path), "--time", "0.5", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    row = [float(v) for v in SEVERAL_ROOTS.split("\r\n")[-3].split()]  # frame 1, at 0.5 s
    names = ["hips", "chest", "chest_end", "prop", "tip", "tip_end"]  # file order: node0 ... node5
    expected = expected_world(row)
    assert sorted(k for k in data if k.startswith("nodes/")) == [f"nodes/node{i}" for i in range(6)]
    for i, name in enumerate(names):
        np.testing.assert_allclose(data[f"nodes/node{i}"], expected[name], atol=1e-9, err_msg=name)


def test_info_of_a_bvh_model_lists_joints_frames_and_rate(tmp_path, capsys):
    path = write_bvh(tmp_path, "roots.bvh", SEVERAL_ROOTS)
    assert main(["info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["motion"] == {
        "joints": ["hips", "chest", "prop", "tip"],
        "end_sites": 2,
        "channels": 11,
        "frames": 3,
        "frame_time": 0.5,
        "fps": 2.0,
    }
    assert info["animations"][0]["name"] == "roots" and info["nodes"] == 6
    assert main(["info", str(path)]) == 0
    text = capsys.readouterr().out
    assert "motion (BVH): 4 joints and 2 End Sites, 3 frames at 2 fps (Frame Time 0.5 s), 11 channels" in text
    assert "      joints: hips, chest, prop, tip" in text


def test_a_bvh_model_is_a_figure_standing_on_y(tmp_path):
    figure = load_model(str(write_bvh(tmp_path, "zup.bvh", ZUP_FIGURE)), Limits())
    names = figure.nodes.names
    world, _, _ = world_poses(figure, resolve_timeline(figure, None), np.array([0.0]))
    at = {name: world[0, i, :3, 3] for i, name in enumerate(names)}
    # Z-up in the file: the head is 60 above the hips along +Y now, the feet 90 below.
    np.testing.assert_allclose(at["Head"] - at["Hips"], [0, 60, 0], atol=1e-9)
    np.testing.assert_allclose(at["LeftFoot"] - at["LeftUpLeg"], [0, -90, 0], atol=1e-9)
    assert names == load_model(str(tmp_path / "zup.bvh"), Limits()).nodes.names  # still the joints, one to one
    ((mesh, skin),) = [(figure.meshes[i.mesh], figure.skins[i.skin]) for i in figure.instances if i.skin is not None]
    assert len(skin.joints) == figure.nodes.count and len(mesh.primitives) == 1
