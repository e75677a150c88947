"""BVH files read into an Asset (DESIGN 4c): the grammar's freedoms, the Euler convention, and one
clear error with the line number for each kind of malformed file, limits, FIFOs."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from skinrender.anim.hierarchy import local_to_model
from skinrender.anim.sample import sample_clip
from skinrender.bvh import load_bvh
from skinrender.errors import BvhLoadError, InputFileError, ResourceLimitError
from skinrender.limits import Limits

ROOT = Path(__file__).resolve().parents[2]

# Two roots; CRLF line ends and tabs; OFFSET after CHANNELS and after a child block; a position
# channel on a non-root joint (only Y, so X and Z come from its OFFSET); orders ZXY, XYZ and a lone
# Yrotation; End Sites; the rig's second tree has no position channels. Columns per frame:
# hips: Xposition Yposition Zposition Zrotation Xrotation Yrotation (6), chest: Yposition Xrotation
# Yrotation Zrotation (4), prop: Yrotation (1) = 11.
SEVERAL_ROOTS = "\r\n".join(
    [
        "HIERARCHY",
        "ROOT hips",
        "{",
        "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
        "\tOFFSET 1.0 2.0 3.0",
        "\tJOINT chest",
        "\t{",
        "\t\tOFFSET\t0\t10\t0",
        "\t\tCHANNELS 4 Yposition Xrotation Yrotation Zrotation",
        "\t\tEnd Site",
        "\t\t{",
        "\t\t\tOFFSET 0 5 0",
        "\t\t}",
        "\t}",
        "}",
        "ROOT prop",
        "{",
        "\tJOINT tip {",
        "\t\tOFFSET 0 0 2",
        "\t\tCHANNELS 0",
        "\t\tEnd Site",
        "\t\t{",
        "\t\t\tOFFSET 1 0 0",
        "\t\t}",
        "\t}",
        "\tOFFSET -4 0 0",
        "\tCHANNELS 1 Yrotation",
        "}",
        "MOTION",
        "Frames: 3",
        "Frame Time: 0.5",
        "0 0 0 0 0 0 10 0 0 0 0",
        "5 6 7 30 45 60\t12 10 20 30 90",
        "-1 -2 -3 -90 10 170 8 -15 25 -35 -45",
        "",
    ]
)


def rx(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def affine(rotation: np.ndarray, translation) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = rotation, translation
    return m


def expected_world(row: list[float]) -> dict[str, np.ndarray]:
    """World matrices of every node for one frame line of SEVERAL_ROOTS, written out by hand:
    intrinsic listed order (R = R1 @ R2 @ R3), a position channel replaces its OFFSET component."""
    x, y, z, hz, hx, hy, cy, cx, cyr, cz, py = row
    hips = affine(rz(hz) @ rx(hx) @ ry(hy), [x, y, z])
    chest = hips @ affine(rx(cx) @ ry(cyr) @ rz(cz), [0, cy, 0])
    prop = affine(ry(py), [-4, 0, 0])
    tip = prop @ affine(np.eye(3), [0, 0, 2])
    return {
        "hips": hips,
        "chest": chest,
        "chest_end": chest @ affine(np.eye(3), [0, 5, 0]),
        "prop": prop,
        "tip": tip,
        "tip_end": tip @ affine(np.eye(3), [1, 0, 0]),
    }


def write(folder: Path, text: str, name: str = "motion.bvh") -> str:
    path = folder / name
    path.write_bytes(text.encode())
    return str(path)


def posed(asset, times) -> np.ndarray:
    return local_to_model(asset.nodes, sample_clip(asset.clips[0], asset.nodes, np.asarray(times, float)))


def test_several_roots_crlf_tabs_any_order_and_position_channels_on_a_joint(tmp_path):
    asset = load_bvh(write(tmp_path, SEVERAL_ROOTS), Limits())
    nodes = asset.nodes
    assert set(nodes.names) == {"hips", "chest", "chest_end", "prop", "tip", "tip_end"}
    assert [nodes.names[p] if p >= 0 else None for p in nodes.parent] == [
        None if n in ("hips", "prop") else {"chest": "hips", "chest_end": "chest", "tip": "prop", "tip_end": "tip"}[n]
        for n in nodes.names
    ]
    # glTF-style indices are the file's order (End Sites included).
    assert [nodes.names[nodes.sorted_index[i]] for i in range(6)] == [
        "hips",
        "chest",
        "chest_end",
        "prop",
        "tip",
        "tip_end",
    ]
    rest = dict(zip(nodes.names, nodes.translation))
    np.testing.assert_array_equal(rest["hips"], [1, 2, 3])
    np.testing.assert_array_equal(rest["prop"], [-4, 0, 0])
    np.testing.assert_array_equal(nodes.rotation, np.tile([0.0, 0, 0, 1], (6, 1)))
    (clip,) = asset.clips
    assert (clip.name, clip.duration, asset.path, asset.meshes) == ("motion", 1.0, str(tmp_path / "motion.bvh"), ())
    assert {c.interpolation for c in clip.channels} == {"LINEAR"}
    animated = sorted((nodes.names[c.node], c.path) for c in clip.channels)
    assert animated == [
        ("chest", "rotation"),
        ("chest", "translation"),
        ("hips", "rotation"),
        ("hips", "translation"),
        ("prop", "rotation"),
    ]
    world = posed(asset, [0.0, 0.5, 1.0])
    rows = [[float(v) for v in line.split()] for line in SEVERAL_ROOTS.split("\r\n")[-4:-1]]
    for frame, row in enumerate(rows):
        expected = expected_world(row)
        for i, name in enumerate(nodes.names):
            np.testing.assert_allclose(world[frame, i], expected[name], atol=1e-9, err_msg=f"{name} frame {frame}")


def test_frames_between_keys_slerp_the_rotation(tmp_path):
    text = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Zrotation\nEnd Site\n{\nOFFSET 1 0 0\n}\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n0\n90\n"
    world = posed(load_bvh(write(tmp_path, text), Limits()), [0.05])
    np.testing.assert_allclose(world[0, 1, :3, 3], [np.cos(np.pi / 4), np.sin(np.pi / 4), 0], atol=1e-12)


def lines(text: str) -> list[str]:
    return text.split("\n")


GOOD = "\n".join(
    [
        "HIERARCHY",  # 1
        "ROOT Hips",  # 2
        "{",  # 3
        "  OFFSET 0 0 0",  # 4
        "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",  # 5
        "  JOINT Spine",  # 6
        "  {",  # 7
        "    OFFSET 0 10 0",  # 8
        "    CHANNELS 3 Zrotation Xrotation Yrotation",  # 9
        "    End Site",  # 10
        "    {",  # 11
        "      OFFSET 0 5 0",  # 12
        "    }",  # 13
        "  }",  # 14
        "}",  # 15
        "MOTION",  # 16
        "Frames: 2",  # 17
        "Frame Time: 0.033333",  # 18
        "0 90 0 0 0 0 0 0 0",  # 19
        "1 90 0 0 0 0 10 0 0",  # 20
    ]
)


def edited(line: int, new: str | None) -> str:
    """GOOD with its line ``line`` (1-based) replaced (None: removed)."""
    rows = GOOD.split("\n")
    rows[line - 1 : line] = [] if new is None else [new]
    return "\n".join(rows)


@pytest.mark.parametrize(
    "text, line, says",
    [
        pytest.param(
            GOOD[: GOOD.index("    End Site")],
            9,
            "ends inside JOINT 'Spine' (line 6): it is truncated",
            id="truncated-hierarchy",
        ),
        pytest.param(GOOD[: GOOD.index("1 90 0")], 19, "ends after 1 of its 2 frames", id="truncated-frames"),
        pytest.param(GOOD[:-6], 20, "6 values, but the hierarchy's CHANNELS make 9 per frame", id="truncated-line"),
        pytest.param(GOOD + "\n2 90 0 0 0 0 0 0 0", 21, "more frame lines than 'Frames: 2'", id="extra-frame"),
        pytest.param(
            edited(20, "1 90 0 0 0 0 10 0"), 20, "8 values, but the hierarchy's CHANNELS make 9", id="short-line"
        ),
        pytest.param(edited(19, "0 90 0 0 0 0 0 0 0 7"), 19, "10 values", id="long-line"),
        pytest.param(edited(20, "1 90 0 0 zero 0 10 0 0"), 20, "'zero' is not a number", id="bad-number"),
        pytest.param(edited(19, "0 90 0 nan 0 0 0 0 0"), 19, "'nan' is not a finite number", id="nan"),
        pytest.param(edited(8, "    OFFSET 0 1e999 0"), 8, "'1e999' is not a finite number", id="inf-offset"),
        pytest.param(edited(8, "    OFFSET 0 10"), 8, "OFFSET needs 3 numbers, found 2", id="short-offset"),
        pytest.param(
            edited(9, "    CHANNELS 3 Zrotation Xrotation Wrotation"),
            9,
            "unknown channel 'Wrotation'",
            id="channel-name",
        ),
        pytest.param(
            edited(9, "    CHANNELS 2 Zrotation Xrotation Yrotation"),
            9,
            "CHANNELS says 2 but names 3",
            id="channel-count",
        ),
        pytest.param(edited(9, "    CHANNELS 3 Zrotation Xrotation Zrotation"), 9, "listed twice", id="channel-twice"),
        pytest.param(edited(9, None), 13, "JOINT 'Spine' (line 6) is closed without CHANNELS", id="no-channels"),
        pytest.param(
            edited(12, None), 12, "the End Site of 'Spine' (line 10) is closed without an OFFSET", id="no-offset"
        ),
        pytest.param(edited(1, "HIERARCH"), 1, "does not start with HIERARCHY", id="not-bvh"),
        pytest.param(edited(2, "JOINT Hips"), 2, "JOINT 'Hips' outside any ROOT", id="joint-outside"),
        pytest.param(edited(14, "  } }"), 15, "'}' that closes nothing", id="extra-brace"),
        pytest.param(edited(15, None), 15, "MOTION before ROOT 'Hips' (line 2) is closed", id="unclosed"),
        pytest.param(edited(7, "  OFFSET 0 10 0"), 7, "expected '{' to open JOINT 'Spine'", id="no-brace"),
        pytest.param(edited(17, "Frames: many"), 17, "expected 'Frames: F' after MOTION", id="frames"),
        pytest.param(edited(18, None), 18, "expected 'Frame Time: T' after Frames", id="no-frame-time"),
        pytest.param(edited(18, "Frame Time: 0"), 18, "Frame Time must be more than 0 seconds", id="frame-time-0"),
        pytest.param(edited(6, "  Spine"), 6, "unexpected 'Spine'", id="unknown-word"),
    ],
)
def test_a_malformed_file_fails_with_its_line_and_what_is_wrong(tmp_path, text, line, says):
    path = write(tmp_path, text)
    with pytest.raises(BvhLoadError) as caught:
        load_bvh(path, Limits())
    assert (caught.value.line, caught.value.path) == (line, path)
    assert says in str(caught.value) and str(caught.value).startswith(f"{path}: line {line}: ")


def test_the_good_file_of_the_error_cases_reads(tmp_path):
    asset = load_bvh(write(tmp_path, GOOD), Limits())
    assert asset.nodes.names == ("Hips", "Spine", "Spine_end") and asset.clips[0].duration == 0.033333


@pytest.mark.parametrize(
    "limits, says",
    [
        (Limits(max_nodes=2), "line 10: 3 joints and End Sites is more than the limit max_nodes=2"),
        (Limits(max_keyframes=1), "line 17: 2 frames is more than the limit max_keyframes=1"),
        (Limits(max_animation_keys=5), "line 17: 6 keys is more than the limit max_animation_keys=5"),
        (Limits(max_file_bytes=100), "is more than the limit max_file_bytes=100"),
    ],
)
def test_joints_frames_keys_and_bytes_are_bounded_by_the_limits(tmp_path, limits, says):
    with pytest.raises(ResourceLimitError, match=says):
        load_bvh(write(tmp_path, GOOD), limits)


def test_a_fifo_is_refused_without_blocking(tmp_path):
    path = tmp_path / "walk.bvh"
    os.mkfifo(path)
    caught: list[BaseException] = []
    worker = threading.Thread(target=lambda: caught.extend(_raised(lambda: load_bvh(str(path), Limits()))), daemon=True)
    worker.start()
    worker.join(10)
    assert not worker.is_alive(), "load_bvh blocked on a FIFO"
    assert isinstance(caught[0], InputFileError) and "FIFO" in str(caught[0])


def _raised(call) -> list[BaseException]:
    try:
        call()
    except BaseException as exc:
        return [exc]
    return []


def test_the_cli_reports_a_truncated_file_in_one_line_with_exit_2(tmp_path):
    path = write(tmp_path, GOOD[: GOOD.index("    End Site")], "walk.bvh")
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    result = subprocess.run(
        [sys.executable, "-m", "skinrender", "info", path], capture_output=True, text=True, timeout=60, env=env
    )
    assert result.returncode == 2
    assert f"{path}: line 9: the file ends inside JOINT 'Spine'" in result.stderr
    assert "Traceback" not in result.stderr


def test_no_frames_gives_no_clip_and_zero_channels_read(tmp_path):
    text = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: 0\nFrame Time: 0.1\n"
    assert load_bvh(write(tmp_path, text), Limits()).clips == ()
    text = text.replace("Frames: 0", "Frames: 2") + "\n\n"
    (clip,) = load_bvh(write(tmp_path, text), Limits()).clips
    assert (clip.channels, clip.duration) == ((), 0.0)  # max_time over no channels
