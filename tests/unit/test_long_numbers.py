"""A number no input means: thousands of digits, or digits that only look like digits ("²" is a
digit to str.isdigit, not to int). In every text input (glTF JSON, timeline JSON and TOML, role
maps, manifests, BVH counts, options) it is one clear message and exit 2, never a traceback."""

from __future__ import annotations

import json
import sys

import pytest

from skinrender.cli import main
from skinrender.errors import TimelineError
from skinrender.limits import Limits
from skinrender.options import whole_number
from skinrender.rolemap import read_role_map

LONG = "1" + "0" * 5000  # more digits than Python converts (4300)
WIDE = "1" + "0" * 400  # an integer beyond any float


def run(argv: list[str], capsys) -> tuple[int, str]:
    code = main(argv)
    return code, capsys.readouterr().err


def gltf(tmp_path, translation: str) -> str:
    document = {"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{"translation": [0, 0, 0]}]}
    path = tmp_path / "model.gltf"
    path.write_text(json.dumps(document).replace("[0, 0, 0]", f"[{translation}, 0, 0]"))
    return str(path)


def test_a_gltf_number_beyond_any_float_is_not_a_finite_number(tmp_path, capsys):
    code, err = run(["info", gltf(tmp_path, WIDE)], capsys)
    assert code == 2 and "Traceback" not in err
    assert "nodes[0].translation[0]: expected a finite number, got 1000000" in err


def test_a_gltf_number_too_long_to_read_is_invalid_json(tmp_path, capsys):
    code, err = run(["info", gltf(tmp_path, LONG)], capsys)
    assert code == 2 and "Traceback" not in err
    assert f"invalid JSON: a number has more than {sys.get_int_max_str_digits()} digits" in err
    assert "set_int_max_str_digits" not in err  # no advice meant for Python programmers


@pytest.mark.parametrize(
    "suffix, text", [(".json", '{"clip": [{"name": "#0", "at": %s}]}'), (".toml", '[[clip]]\nname = "#0"\nat = %s\n')]
)
def test_a_timeline_file_number_too_long_to_read_is_one_message(tmp_path, capsys, suffix, text):
    timeline = tmp_path / f"timeline{suffix}"
    timeline.write_text(text % LONG)
    code, err = run(["--timeline", str(timeline), "--out", str(tmp_path / "out.png")], capsys)
    kind = suffix[1:].upper()
    assert code == 2 and "Traceback" not in err
    assert f"timeline{suffix}: not valid {kind}: a number has more than" in err


def test_a_role_map_number_too_long_to_read_is_one_message(tmp_path):
    roles = tmp_path / "map.toml"
    roles.write_text(f"[roles]\nhips = {LONG}\n")
    with pytest.raises(
        TimelineError,
        match=f"map.toml: cannot read the role map: a number has more than {sys.get_int_max_str_digits()} digits$",
    ):
        read_role_map(str(roles), Limits())


def test_a_manifest_number_too_long_to_read_is_one_message(tmp_path, capsys):
    manifest = tmp_path / "jobs.json"
    manifest.write_text(f'{{"job": [{{"out": "a.png", "frames": {LONG}}}]}}')
    code, err = run(["batch", str(manifest)], capsys)
    assert code == 2 and "jobs.json: not valid JSON: a number has more than" in err


HIERARCHY = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS %s Xposition Yposition Zposition\n  End Site\n  {\n    OFFSET 0 1 0\n  }\n}\n"


@pytest.mark.parametrize(
    "channels, frames, expected",
    [
        ("²", "1", "line 5: CHANNELS needs a count, then that many channel names"),
        (LONG, "1", "line 5: CHANNELS needs a count, then that many channel names"),
        ("3", "²", "line 12: expected 'Frames: F' after MOTION"),
        ("3", LONG, "line 12: expected 'Frames: F' after MOTION"),
    ],
    ids=["superscript channel count", "long channel count", "superscript frames", "long frames"],
)
def test_a_bvh_count_that_is_no_count_is_one_message(tmp_path, capsys, channels, frames, expected):
    path = tmp_path / "motion.bvh"
    path.write_text(HIERARCHY % channels + f"MOTION\nFrames: {frames}\nFrame Time: 0.04\n0 0 0\n")
    code, err = run(["info", str(path)], capsys)
    assert code == 2 and "Traceback" not in err
    assert expected in err, err


@pytest.mark.parametrize("value", ["²", "٣", LONG, "1 2", "+-1"])
def test_an_option_needing_a_whole_number_refuses_what_only_looks_like_one(tmp_path, capsys, value):
    code, err = run(["--msaa", value, "--out", str(tmp_path / "out.png")], capsys)
    assert code == 2 and "Traceback" not in err
    assert "--msaa" in err and "expected a whole number" in err


def test_whole_numbers_are_ascii_digits_of_reasonable_length():
    assert [whole_number(t) for t in ("0", "0042", "9" * 30)] == [0, 42, int("9" * 30)]
    assert [whole_number(t) for t in ("", "-1", "+1", "²", "٣", "1.0", " 1", "9" * 31)] == [None] * 8
    assert [whole_number(t, signed=True) for t in ("-7", "+7", "--7")] == [-7, 7, None]
