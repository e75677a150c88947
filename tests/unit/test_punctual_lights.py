"""KHR_lights_punctual without GL: the loader reads and checks the file's lights, `info` lists them,
`--lights` parses, and each frame's lights sit where the posed nodes put them."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from fixtures import builders
from fixtures.lights import EXTENSION, lit_panel
from skinrender import drawlist
from skinrender.errors import GltfValidationError, OptionError
from skinrender.gltf import load_asset
from skinrender.job import RenderJob
from skinrender.pipeline import prepare
from skinrender.renderer.scene import DIRECTIONAL, POINT, SPOT

SPOT_LIGHT = {"type": "spot", "name": "lamp", "color": [1, 0.5, 0.25], "intensity": 30, "range": 4.0,
              "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.6}}  # fmt: skip


def save(tmp_path, lights, placements, name="lit"):
    doc, blob = lit_panel(lights, placements)
    return builders.save_dict(doc, blob, tmp_path, name, "glb")


def test_the_loader_reads_each_placed_light(tmp_path):
    path = save(
        tmp_path,
        [SPOT_LIGHT, {"type": "directional"}, {"type": "point", "intensity": 2.5}],
        [{"light": 0, "translation": [0, 0, 1]}, {"light": 1}, {"light": 2}, {"light": 2, "name": "again"}],
    )
    asset = load_asset(path)
    spot, sun, bulb, again = asset.lights
    assert (spot.name, spot.kind, spot.color, spot.intensity, spot.range) == ("lamp", "spot", (1, 0.5, 0.25), 30, 4)
    assert (spot.inner_cone, spot.outer_cone) == (0.2, 0.6)
    assert asset.nodes.names[spot.node] == "node_1"
    # The extension's defaults: white, intensity 1, no range.
    assert (sun.kind, sun.color, sun.intensity, sun.range) == ("directional", (1, 1, 1), 1, None)
    # One light placed by two nodes shines twice.
    assert (bulb.kind, again.kind, bulb.intensity) == ("point", "point", 2.5)
    assert asset.nodes.names[again.node] == "again"


def test_a_spot_without_cone_angles_takes_the_extension_defaults(tmp_path):
    (spot,) = load_asset(save(tmp_path, [{"type": "spot"}], [{"light": 0}])).lights
    assert (spot.inner_cone, spot.outer_cone) == (0.0, math.pi / 4)


@pytest.mark.parametrize(
    "light, where, says",
    [
        ({"color": [1, 1, 1]}, "lights[0].type", "required field is missing"),
        ({"type": "point", "intensity": -1}, "lights[0].intensity", "must be >= 0"),
        ({"type": "point", "color": [1, 2, 1]}, "lights[0].color", "in [0, 1]"),
        ({"type": "point", "color": [1, 1]}, "lights[0].color", "expected 3 items"),
        ({"type": "point", "range": 0}, "lights[0].range", "must be more than 0"),
        ({"type": "point", "range": -2}, "lights[0].range", "must be more than 0"),
        ({"type": "spot", "spot": {"innerConeAngle": 0.5, "outerConeAngle": 0.5}}, "innerConeAngle", "less than"),
        ({"type": "spot", "spot": {"innerConeAngle": -0.1}}, "innerConeAngle", "must be >= 0"),
        ({"type": "spot", "spot": {"outerConeAngle": 2.0}}, "outerConeAngle", "at most pi/2"),
        ({"type": "spot", "spot": {"outerConeAngle": 0}}, "outerConeAngle", "more than 0"),
        ({"type": 7}, "lights[0].type", "expected a string"),
    ],
)
def test_a_light_against_the_extension_is_refused_with_its_place(tmp_path, light, where, says):
    with pytest.raises(GltfValidationError) as caught:
        load_asset(save(tmp_path, [light], [{"light": 0}]))
    message = str(caught.value)
    assert f"extensions.{EXTENSION}." in message and where in message and says in message


def test_a_node_naming_a_light_the_file_lacks_is_refused(tmp_path):
    with pytest.raises(GltfValidationError) as caught:
        load_asset(save(tmp_path, [{"type": "point"}], [{"light": 3}]))
    assert f"nodes[1].extensions.{EXTENSION}.light" in str(caught.value)
    assert "index 3 out of range (the file has 1 lights)" in str(caught.value)


def test_a_light_type_the_extension_does_not_define_is_skipped_with_a_warning(tmp_path):
    asset = load_asset(save(tmp_path, [{"type": "area"}, {"type": "point"}], [{"light": 0}, {"light": 1}]))
    assert [light.kind for light in asset.lights] == ["point"]
    assert any("'area'" in w and "ignored" in w for w in asset.warnings)


def test_lights_outside_the_shown_scene_are_not_placed(tmp_path):
    doc, blob = lit_panel([{"type": "point"}], [{"light": 0}])
    doc["scenes"][0]["nodes"].remove(1)  # the light's node is in no scene now
    assert load_asset(builders.save_dict(doc, blob, tmp_path, "off", "glb")).lights == ()


def test_the_extension_is_supported_so_a_file_requiring_it_loads(tmp_path):
    doc, blob = lit_panel([{"type": "point"}], [{"light": 0}])
    doc["extensionsRequired"] = [EXTENSION]
    doc["extensionsUsed"] = [*doc["extensionsUsed"], EXTENSION]
    asset = load_asset(builders.save_dict(doc, blob, tmp_path, "req", "glb"))
    assert len(asset.lights) == 1 and not any(EXTENSION in w for w in asset.warnings)


# -- the option ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "given, lights",
    [
        (None, ("environment", "key")),
        ("none", ()),
        ("environment", ("environment",)),
        ("file,key", ("key", "file")),
        (" key , environment ,file", ("environment", "key", "file")),
        (["file"], ("file",)),
    ],
)
def test_lights_parse_into_the_job(given, lights):
    assert RenderJob.from_options({"lights": given}).lighting.lights == lights


@pytest.mark.parametrize("given", ["", "sun", "none,key", "key,,lamp", 3])
def test_bad_lights_are_an_option_error(given):
    with pytest.raises(OptionError) as caught:
        RenderJob.from_options({"lights": given})
    assert caught.value.option == "lights"


@pytest.mark.parametrize("given, value", [(None, None), ("1", 1), (16, 16)])
def test_anisotropy_parses_into_the_job(given, value):
    assert RenderJob.from_options({"anisotropy": given}).image.anisotropy == value


@pytest.mark.parametrize("given", ["0", 17, "2.5", "max"])
def test_bad_anisotropy_is_an_option_error(given):
    with pytest.raises(OptionError):
        RenderJob.from_options({"anisotropy": given})


# -- info -----------------------------------------------------------------------------------------------


def run_info(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "skinrender", "info", *args], capture_output=True, text=True, timeout=120
    )


def test_info_lists_the_files_lights(tmp_path):
    path = save(tmp_path, [SPOT_LIGHT, {"type": "directional", "intensity": 3}], [{"light": 0}, {"light": 1}])
    text = run_info(str(path))
    assert text.returncode == 0, text.stderr
    assert "lights (2" in text.stdout
    (spot_line,) = [line for line in text.stdout.splitlines() if "lamp" in line]
    assert "spot" in spot_line and "30 cd" in spot_line and "range 4" in spot_line and "11.46-34.38 deg" in spot_line
    assert any("directional" in line and "3 lx" in line for line in text.stdout.splitlines())
    shown = json.loads(run_info(str(path), "--json").stdout)["lights"]
    assert shown[0] == {
        "name": "lamp",
        "type": "spot",
        "node": "node_1",
        "color": [1.0, 0.5, 0.25],
        "intensity": 30.0,
        "range": 4.0,
        "inner_cone_angle": 0.2,
        "outer_cone_angle": 0.6,
    }
    assert shown[1]["type"] == "directional" and "inner_cone_angle" not in shown[1]


# -- lights per frame -------------------------------------------------------------------------------------


def test_frame_lights_follow_the_world_matrices(tmp_path):
    asset = load_asset(save(tmp_path, [{"type": "spot"}, {"type": "directional"}], [{"light": 0}, {"light": 1}]))
    angle = np.radians([0.0, 90.0])
    world = np.tile(np.eye(4), (2, asset.nodes.count, 1, 1))
    # Frame f: every node turned by angle[f] about +Y, moved to (f, 2, 0), and scaled by 3.
    c, s = np.cos(angle), np.sin(angle)
    world[:, :, 0, 0], world[:, :, 0, 2], world[:, :, 2, 0], world[:, :, 2, 2] = (c[:, None], s[:, None],
                                                                               -s[:, None], c[:, None])  # fmt: skip
    world[:, :, :3, :3] *= 3.0
    world[:, :, 0, 3], world[:, :, 1, 3] = np.arange(2)[:, None], 2.0
    frames = drawlist.frame_lights(asset, world)
    assert list(frames[0].kind) == [SPOT, DIRECTIONAL]
    np.testing.assert_allclose(frames[1].position, [[1, 2, 0], [1, 2, 0]])
    # -Z turned 90 deg about +Y is -X; unit length whatever the scale.
    np.testing.assert_allclose(frames[0].direction, [[0, 0, -1]] * 2, atol=1e-6)
    np.testing.assert_allclose(frames[1].direction, [[-1, 0, 0]] * 2, atol=1e-6)
    np.testing.assert_allclose(frames[0].cone[0], [1.0, math.cos(math.pi / 4)], rtol=1e-6)


def test_lights_on_animated_nodes_move_with_them(tmp_path):
    # rigid_hierarchy's "arm" turns 0 -> 90 deg about +Z over 1 s; a lamp under it at (1, 0, 0),
    # turned 90 deg about +Y so that it shines along -X.
    doc = builders.as_dict(builders.rigid_hierarchy())
    blob = builders.rigid_hierarchy().binary_blob()
    half = math.sqrt(0.5)
    doc["nodes"][0]["children"].append(2)
    doc["nodes"].append(
        {
            "name": "lamp",
            "translation": [1, 0, 0],
            "rotation": [0, half, 0, half],
            "extensions": {EXTENSION: {"light": 0}},
        }
    )
    doc["extensions"] = {EXTENSION: {"lights": [{"type": "spot", "intensity": 5, "color": [1, 1, 0.5]}]}}
    path = builders.save_dict(doc, blob, tmp_path, "swing", "glb")
    job = RenderJob.from_options({"model": str(path), "lights": "environment,file", "fps": 4, "frames": 3})
    prepared = prepare(job)
    frames = list(prepared.frame_inputs(prepared.plan.indices))
    angle = np.radians([0.0, 22.5, 45.0])  # t = 0, 0.25, 0.5: the clip slerps 0 -> 90 deg over 1 s
    for frame, a in zip(frames, angle):
        np.testing.assert_allclose(frame.lights.position, [[np.cos(a), np.sin(a), 0]], atol=1e-6)
        np.testing.assert_allclose(frame.lights.direction, [[-np.cos(a), -np.sin(a), 0]], atol=1e-6)
        np.testing.assert_allclose(frame.lights.color, [[5, 5, 2.5]])
        assert list(frame.lights.kind) == [SPOT]


@pytest.mark.parametrize("options", [{"lights": "environment,key"}, {"lights": "file", "shade": "unlit"}])
def test_frames_carry_no_lights_unless_the_lit_view_asks_for_the_files(tmp_path, options):
    path = save(tmp_path, [{"type": "point"}], [{"light": 0, "translation": [0, 0, 1]}])
    prepared = prepare(RenderJob.from_options({"model": str(path), **options}))
    assert next(prepared.frame_inputs([0])).lights is None


def test_frame_lights_of_a_point_light_read_no_cone(tmp_path):
    asset = load_asset(save(tmp_path, [{"type": "point", "range": 2}], [{"light": 0}]))
    (lights,) = drawlist.frame_lights(asset, np.tile(np.eye(4), (1, asset.nodes.count, 1, 1)))
    assert list(lights.kind) == [POINT] and list(lights.range) == [2.0]
