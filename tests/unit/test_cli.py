"""The command line in-process: exit codes, messages, info and pose files (no GL needed)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from skinrender.cli import main, parse_arguments
from skinrender.cli.options import given_options
from skinrender.errors import OptionError
from tests.fixtures import builders


def test_help_documents_the_exit_codes(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--help"])
    assert exit_.value.code == 0
    assert "exit codes" in capsys.readouterr().out


def test_info_lists_animations_with_index_and_duration(strip, capsys):
    assert main(["info", strip]) == 0
    out = capsys.readouterr().out
    assert "bend" in out and "1.000 s" in out and "2 joints" in out


def test_info_json(strip, capsys):
    assert main(["info", strip, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert [(a["name"], a["duration"]) for a in info["animations"]] == [("bend", 1.0)]
    assert info["skins"][0]["joints"] == 2


def test_unknown_animation_lists_the_clips_and_exits_2(strip, tmp_path, capsys):
    assert main([strip, "--anim", "bnd", "--out", str(tmp_path / "f/")]) == 2
    err = capsys.readouterr().err
    assert "animation 'bnd' not found" in err and "bend" in err and "Did you mean 'bend'?" in err
    assert "Traceback" not in err
    assert not (tmp_path / "f").exists()


def test_corrupt_file_exits_2_without_traceback(tmp_path, capsys):
    bad = tmp_path / "walk.glb"
    bad.write_bytes(b"PK\x03\x04 not a model")
    assert main(["info", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "walk.glb" in err and "Traceback" not in err


@pytest.mark.parametrize(
    "options, fragment",
    [
        (["--size", "0x0"], "--size 0x0"),
        (["--size", "big"], "--size big"),
        (["--fps", "-5"], "--fps -5"),
        (["--timeline", "bend@x"], "timeline"),
        (["--out", "movie.avi"], "avi"),
        (["--frame-range", "5-2"], "--frame-range"),
        (["--camera", "1,2"], "--camera"),
        (["--limit", "max_bananas=3"], "--limit"),
    ],
)
def test_nonsense_options_exit_2(strip, tmp_path, capsys, options, fragment):
    assert main([strip, "--out", str(tmp_path / "f/"), *options]) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err


def test_pose_file_keys_and_values_at_the_end_of_the_bend(strip, tmp_path):
    out = tmp_path / "pose.npz"
    assert main(["pose", strip, "--anim", "bend", "--time", "0.999999", "--out", str(out)]) == 0
    pose = np.load(out)
    # builders.two_bone_strip at t=1: root = T(1,0,0); tip joint = T(1,1,0) Rz(90) T(0,-1,0).
    # vertex 0 (-0.5,0,0), all root: (0.5, 0, 0). vertex 4 (-0.5,2,0), all tip: (-1,-0.5)+(1,1) = (0, 0.5).
    # vertex 2 (-0.5,1,0), half each: 0.5 (0.5, 1) + 0.5 ((0,-0.5) + (1,1)) = (0.75, 0.75).
    positions = pose["positions/node0_prim0"]
    assert positions.dtype == np.float32 and positions.shape == (6, 3)
    np.testing.assert_allclose(positions[[0, 2, 4]], [[0.5, 0, 0], [0.75, 0.75, 0], [0, 0.5, 0]], atol=1e-5)
    assert pose["nodes/node2"].shape == (4, 4) and pose["nodes/node2"].dtype == np.float64
    meta = json.loads(str(pose["meta"]))
    assert meta["t"] == pytest.approx(0.999999)
    assert meta["clips"][0]["name"] == "bend" and meta["clips"][0]["weight"] == 1.0


def test_pose_json_has_the_same_content(strip, tmp_path):
    assert main(["pose", strip, "--time", "0.5", "--out", str(tmp_path / "p.npz")]) == 0
    assert main(["pose", strip, "--time", "0.5", "--out", str(tmp_path / "p.json")]) == 0
    npz, doc = np.load(tmp_path / "p.npz"), json.loads((tmp_path / "p.json").read_text())
    np.testing.assert_allclose(np.array(doc["positions/node0_prim0"]), npz["positions/node0_prim0"])
    assert doc["meta"]["clips"][0]["local_time"] == pytest.approx(0.5)


def test_pose_refuses_to_overwrite(strip, tmp_path, capsys):
    out = tmp_path / "p.json"
    out.write_text("keep")
    assert main(["pose", strip, "--time", "0", "--out", str(out)]) == 2
    assert out.read_text() == "keep"


def test_loops_of_a_multi_clip_timeline_are_refused(tmp_path, capsys):
    model = str(builders.save(builders.two_bone_strip(), tmp_path, "strip", "glb"))
    assert main([model, "--timeline", "bend@0, bend@0.5+0.2", "--loops", "1", "--out", str(tmp_path / "f/")]) == 2
    assert "--loops 1: repeats one clip" in capsys.readouterr().err


def test_info_without_a_model_lists_the_dancers_three_clips(capsys):
    assert main(["info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["model"] == "dancer (embedded)"
    assert [(a["name"], a["duration"]) for a in info["animations"]] == [
        ("hip-hop", 2.0),
        ("rumba", 3.2),
        ("flair", 1.6),
    ]


def test_pose_meta_names_every_node_and_each_skins_joints(strip, tmp_path):
    assert main(["pose", strip, "--time", "0.5", "--out", str(tmp_path / "p.json")]) == 0
    meta = json.loads((tmp_path / "p.json").read_text())["meta"]
    assert meta["node_names"] == {"node0": "strip", "node1": "root", "node2": "tip"}
    assert meta["skins"] == [{"skin": 0, "name": "rig", "joints": ["root", "tip"], "nodes": ["node1", "node2"]}]


def test_info_shows_bounds_materials_and_joint_names(strip, capsys):
    assert main(["info", strip, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["skins"][0]["joint_names"] == ["root", "tip"]
    # the strip's rest pose is its bind pose: the box of its six vertices, x -0.5..0.5, y 0..2, z 0
    assert info["bounds"] == {"min": [-0.5, 0.0, 0.0], "max": [0.5, 2.0, 0.0], "size": [1.0, 2.0, 0.0]}
    assert info["materials"] == []  # the strip uses the default material
    assert main(["info", strip]) == 0
    text = capsys.readouterr().out
    assert "joints: root, tip" in text and "bounds (rest pose): min (-0.5, 0, 0)  max (0.5, 2, 0)" in text
    assert "materials (0):\n  (none)" in text


def test_info_lists_the_dancers_materials(capsys):
    assert main(["info", "--json"]) == 0
    materials = json.loads(capsys.readouterr().out)["materials"]
    assert [m["name"] for m in materials] == ["skin", "shirt", "trousers", "shoes", "hair"]
    assert all(m["alpha_mode"] == "OPAQUE" and m["textures"] == [] for m in materials)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--up", "0,0,0"], "--up 0,0,0: the direction must not be zero"),
        (["--fps", "1e9"], "--fps 1e9: must be between 0 and 1000"),
        (["--duration", "1e12"], "more than the limit max_frames=1,000,000"),
        (["--elevation", "inf"], "--elevation inf: must be a finite number"),
    ],
)
def test_absurd_numbers_exit_2_with_one_line_and_leave_no_folder(strip, tmp_path, capsys, args, message):
    out = tmp_path / "deep" / "frames"
    assert main([str(strip), "--anim", "bend", "--out", str(out) + "/", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "deep").exists()


@pytest.mark.parametrize(
    "argv, ground",
    [([], None), (["--ground"], "floor"), (["--ground", "shadow"], "shadow"), (["--ground", "floor"], "floor")],
)
def test_ground_takes_an_optional_mode(argv, ground):
    import argparse

    from skinrender.cli import render
    from skinrender.cli.options import given_options
    from skinrender.job import RenderJob

    parser = argparse.ArgumentParser()
    render.add_arguments(parser)
    job = RenderJob.from_options(given_options(parser.parse_args(["model.glb", *argv])))
    assert job.image.ground == ground


def test_manifest_and_keyword_ground_booleans_still_work():
    from skinrender.job import RenderJob

    assert RenderJob.from_options({"ground": True}).image.ground == "floor"
    assert RenderJob.from_options({"ground": False}).image.ground is None
    with pytest.raises(OptionError, match="floor or shadow"):
        RenderJob.from_options({"ground": "carpet"})


def test_camera_rows_reach_the_job():
    from skinrender.job import RenderJob

    camera = RenderJob.from_options(
        {"view": "left", "front": "-z", "margin": "0.2", "turn_seconds": "6", "elevation": "5"}
    ).camera
    assert (camera.view, camera.front, camera.margin, camera.turn_seconds, camera.elevation) == (
        "left",
        "-z",
        0.2,
        6.0,
        5.0,
    )
    assert camera.azimuth is None  # the view's
    with pytest.raises(OptionError, match="three-quarter"):
        RenderJob.from_options({"view": "side"})


@pytest.mark.parametrize(
    "name, content, message",
    [
        ("missing.hdr", None, "missing.hdr: environment file not found"),
        (
            "flat.hdr",
            b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 4 +X 4\n" + bytes(64),
            "not an equirectangular panorama",
        ),
    ],
)
def test_a_bad_environment_exits_2_before_any_gl_or_output(
    strip, tmp_path, capsys, monkeypatch, name, content, message
):
    def no_gl(*args, **kwargs):
        pytest.fail("a GL context was created before the environment was read")

    monkeypatch.setattr("skinrender.renderer.device.create_context", no_gl)
    monkeypatch.chdir(tmp_path)  # a relative --environment is relative to the current folder
    if content is not None:
        (tmp_path / name).write_bytes(content)
    out = tmp_path / "deep" / "frames"
    assert main([strip, "--anim", "bend", "--environment", name, "--out", str(out) + "/"]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "deep").exists()


def test_values_that_start_with_a_dash_need_no_equals_sign():
    # argparse would take "-z" and "-2,1.5,3" for flags; skinrender attaches them to their option.
    spaced = parse_arguments(["render", "--front", "-z", "--camera", "-2,1.5,3", "--target", "-0.5,1,0"])
    joined = parse_arguments(["render", "--front=-z", "--camera=-2,1.5,3", "--target=-0.5,1,0"])
    assert given_options(spaced) == given_options(joined)
    assert given_options(spaced)["front"] == "-z"


def test_an_option_followed_by_a_flag_still_lacks_its_value(capsys):
    with pytest.raises(SystemExit) as stop:
        parse_arguments(["render", "--anim", "--out", "x.png"])
    assert stop.value.code == 2
    assert "argument --anim: expected one argument" in capsys.readouterr().err
