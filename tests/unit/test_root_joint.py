"""Which joint in-place root motion holds (DESIGN.md 4b, issue #23): the body's joint, the hips,
not an IK control beside them; --root-joint / root_joint choose another; info, the run report and
`pose --root-motion` say and do what render does."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from test_pipeline import FakeDevice

from fixtures import builders
from skinrender.anim.rootmotion import body_joint, joint_weights
from skinrender.cli import _parsers, main
from skinrender.cli.info import describe
from skinrender.errors import OptionError, TimelineError
from skinrender.gltf import load_asset
from skinrender.job import RenderJob
from skinrender.options import GROUPS, option
from skinrender.pipeline import prepare, run
from skinrender.posing import resolve_timeline, world_poses
from skinrender.timeline_spec import load_timeline_file

MODELS = Path(__file__).resolve().parents[3] / "shared" / "models"
HALF = np.array([0.5])  # builders.walker_with_control at its middle key


@pytest.fixture
def walker_path(tmp_path) -> str:
    return str(builders.save(builders.walker_with_control(), tmp_path, "walker"))


@pytest.fixture
def walker(walker_path):
    return load_asset(walker_path)


def position(asset, world, name: str) -> np.ndarray:
    """(F, 3) world translation of the node called ``name``."""
    return world[:, asset.nodes.names.index(name), :3, 3]


def test_joint_weights_count_skinned_and_rigid_vertices(walker):
    weights = dict(zip(walker.nodes.names, joint_weights(walker)))
    # builders.walker_with_control: 4, 3, 3, 3 whole triangles; foot_ik carries the rigid foot's 3 vertices.
    assert weights == {
        "walker": 0,
        "Armature": 0,
        "root": 0,
        "foot_ik": 3,
        "hips": 12,
        "leg.L": 9,
        "leg.R": 9,
        "spine": 9,
        "foot": 0,
    }


def test_the_hips_not_the_ik_control_are_the_root_joint(walker):
    # foot_ik and hips are both translated at depth 2, foot_ik first: "shallowest translated" took foot_ik.
    assert walker.nodes.names[body_joint(walker)] == "hips"  # 39 of 42 vertices hang from the hips


def test_in_place_holds_the_hips_and_moves_the_whole_figure(walker):
    keep = world_poses(walker, resolve_timeline(walker, "walk"), HALF)[0]
    world = world_poses(walker, resolve_timeline(walker, "walk", root_motion="in-place"), HALF)[0]
    # keep at 0.5 s: hips (0.5, 1.1, 1), foot_ik (0.8, 0, 2.5); in place the hips go back over
    # their first key (0, ., 0), keeping the bounce, and the figure moves with them by (-0.5, 0, -1).
    np.testing.assert_allclose(position(walker, world, "hips"), [[0, 1.1, 0]], atol=1e-6)
    np.testing.assert_allclose(position(walker, world, "foot_ik"), [[0.3, 0, 1.5]], atol=1e-6)
    np.testing.assert_allclose(position(walker, world, "foot"), [[0.3, 0, 1.5]], atol=1e-6)
    np.testing.assert_array_equal(world[:, :2], keep[:, :2])  # the mesh node and the Armature: not the figure
    np.testing.assert_array_equal(world[..., :3, :3], keep[..., :3, :3])  # only shifted, never turned


def test_root_joint_option_overrides_the_rule(walker):
    timeline = resolve_timeline(walker, "walk", root_motion="in-place", root_joint="foot_ik")
    world = world_poses(walker, timeline, HALF)[0]
    # foot_ik held at its first key (0.3, 0, 0): the figure moves by (-0.5, 0, -2.5).
    np.testing.assert_allclose(position(walker, world, "foot_ik"), [[0.3, 0, 0]], atol=1e-6)
    np.testing.assert_allclose(position(walker, world, "hips"), [[0, 1.1, -1.5]], atol=1e-6)
    with pytest.raises(OptionError, match=r"no skin joint is called 'hip'; did you mean hips\?") as caught:
        resolve_timeline(walker, "walk", root_joint="hip")
    assert caught.value.option == "root_joint"
    with pytest.raises(OptionError, match="no skin joint is called 'Armature'"):  # a node, but no joint
        resolve_timeline(walker, "walk", root_joint="Armature")


def test_timeline_files_name_the_root_joint_and_the_option_wins(walker, tmp_path):
    path = tmp_path / "t.json"
    path.write_text(json.dumps({"clip": [{"anim": "walk"}], "root_motion": "in-place", "root_joint": "foot_ik"}))
    names = walker.nodes.names
    assert names[load_timeline_file(str(path), walker).root_joint] == "foot_ik"
    assert names[resolve_timeline(walker, str(path), root_joint="hips").root_joint] == "hips"
    for value, message in (
        ("foot", "root_joint: no skin joint is called 'foot'; did you mean .*foot_ik"),
        (3, "a string"),
    ):
        path.write_text(json.dumps({"clip": [{"anim": "walk"}], "root_joint": value}))
        with pytest.raises(TimelineError, match=message):
            load_timeline_file(str(path), walker)


def _option_rows(command: str) -> set[str]:
    parser = _parsers()[1][command]
    return {action.dest.removeprefix("opt_") for action in parser._actions if action.dest.startswith("opt_")}


def test_pose_takes_every_timeline_option_render_takes():
    render, pose = _option_rows("render"), _option_rows("pose")
    timeline_rows = {name for name in render if option(name).group == GROUPS[0]}
    assert {"anim", "timeline", "root_motion", "root_joint"} <= timeline_rows
    assert timeline_rows <= pose


def test_pose_root_motion_equals_renders_posing(walker_path, tmp_path):
    out = tmp_path / "pose.npz"
    flags = ["--anim", "walk", "--root-motion", "in-place", "--root-joint", "foot_ik"]
    assert main(["pose", walker_path, *flags, "--time", "0.5", "--out", str(out)]) == 0
    pose = np.load(out)
    job = RenderJob.from_options(
        {"model": walker_path, "anim": "walk", "root_motion": "in-place", "root_joint": "foot_ik", "start": 0.5}
        | {"frames": 1, "shade": "unlit"}
    )
    prepared = prepare(job)  # what render poses: PreparedJob.frame_inputs reads these world poses
    world = world_poses(prepared.asset, prepared.timeline, prepared.plan.time_of(np.array([0])))[0][0]
    nodes = prepared.asset.nodes
    for sorted_index, gltf_index in enumerate(nodes.gltf_index):
        np.testing.assert_array_equal(pose[f"nodes/node{gltf_index}"], world[sorted_index])
    np.testing.assert_allclose(pose[f"nodes/node{3}"][:3, 3], [0.3, 0, 0], atol=1e-6)  # foot_ik held
    assert prepared.root_joint == "foot_ik"


def test_info_and_the_run_report_name_the_root_joint(walker_path, walker, tmp_path, capsys):
    assert describe(walker, "walker.glb")["root_joint"] == "hips"
    assert main(["info", walker_path]) == 0
    assert "root joint (held by --root-motion in-place): hips" in capsys.readouterr().out.splitlines()
    options = {"model": walker_path, "frames": 1, "size": "8x6", "msaa": 0, "shade": "unlit"}
    for extra, held in (({"root_motion": "in-place"}, "hips"), ({}, None)):
        job = RenderJob.from_options({**options, **extra, "out": str(tmp_path / f"{held}/")})
        assert run(job, device=FakeDevice([])).to_json()["root_joint"] == held  # None: root motion kept


# ---- the README's robot ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def robot():
    return load_asset(str(MODELS / "RobotExpressive.glb"))


def robot_joint(robot, name: str) -> int:
    """The skin joint called ``name`` (the exporter repeats bone names on the mesh nodes)."""
    return next(j for j in robot.skins[0].joints if robot.nodes.names[j] == name)


@pytest.mark.models
@pytest.mark.skipif(not (MODELS / "RobotExpressive.glb").is_file(), reason=f"RobotExpressive.glb not in {MODELS}")
def test_robot_walks_in_place_on_its_feet(robot):
    """Walking at 0.4 s: the left foot's IK control stepped 1.43 units away when it was the root."""
    body, foot = robot_joint(robot, "Body"), robot_joint(robot, "Foot.L")
    assert body_joint(robot) == body
    times = np.arange(0.0, 0.96, 0.04)
    keep = world_poses(robot, resolve_timeline(robot, "Walking"), times)[0]
    world = world_poses(robot, resolve_timeline(robot, "Walking", root_motion="in-place"), times)[0]
    first = world_poses(robot, resolve_timeline(robot, "Walking"), np.zeros(1))[0][0]
    np.testing.assert_allclose(world[:, body, [0, 2], 3], np.broadcast_to(first[body, [0, 2], 3], (len(times), 2)))
    # The pose is the walk's: the foot keeps its place under the body and its step.
    np.testing.assert_allclose(
        world[:, foot, :3, 3] - world[:, body, :3, 3], keep[:, foot, :3, 3] - keep[:, body, :3, 3]
    )
    at = np.searchsorted(times, 0.4)
    assert np.linalg.norm(world[at, foot, :3, 3] - keep[at, foot, :3, 3]) < 0.05  # the body's sway, not a step
    assert np.ptp(world[:, foot, 2, 3]) > 1.0  # still stepping


@pytest.mark.models
@pytest.mark.skipif(not (MODELS / "RobotExpressive.glb").is_file(), reason=f"RobotExpressive.glb not in {MODELS}")
def test_robot_body_stays_on_the_spot_when_it_travels(robot):
    body = robot_joint(robot, "Body")
    times = np.linspace(0.0, robot.clips[[c.name for c in robot.clips].index("Death")].duration, 25)
    keep = world_poses(robot, resolve_timeline(robot, "Death"), times)[0]
    world = world_poses(robot, resolve_timeline(robot, "Death", root_motion="in-place"), times)[0]
    assert np.ptp(keep[:, body, 2, 3]) > 0.9  # falling back, the body travels a unit
    assert np.ptp(world[:, body, [0, 2], 3], axis=0).max() < 1e-9  # in place it stays
    np.testing.assert_array_equal(world[:, body, 1, 3], keep[:, body, 1, 3])  # and still falls down


@pytest.mark.models
@pytest.mark.skipif(not (MODELS / "Soldier.glb").is_file(), reason=f"Soldier.glb not in {MODELS}")
def test_mixamo_hips_stay_the_root_joint():
    assert describe(load_asset(str(MODELS / "Soldier.glb")), "Soldier.glb")["root_joint"] == "mixamorig:Hips"
