"""`skinrender info` lists each clip's animated joints, so that a user can pick a layer's mask."""

from __future__ import annotations

from pathlib import Path

import pytest

from fixtures import builders
from skinrender.cli.info import describe, format_text
from skinrender.gltf import load_asset


def test_info_lists_each_clips_animated_joints_in_hierarchy_order(tmp_path):
    asset = load_asset(str(builders.save(builders.two_bone_strip(), tmp_path, "strip", "glb")))
    info = describe(asset, "strip.glb")
    assert [a["joints"] for a in info["animations"]] == [["root", "tip"]]  # "bend" moves the root, turns the tip
    assert "      animates 2: root, tip" in format_text(info).splitlines()


def test_long_joint_lists_wrap_under_their_clip(tmp_path):
    info = describe(load_asset(str(builders.save(builders.two_bone_strip(), tmp_path, "strip", "glb"))), "strip.glb")
    names = [f"mixamorig:Joint-{k}" for k in range(30)]
    info["animations"][0]["joints"] = names
    lines = format_text(info).splitlines()
    start = lines.index(next(line for line in lines if line.startswith("      animates 30: mixamorig:Joint-0,")))
    wrapped = [lines[start]] + [line for line in lines[start + 1 :] if line.startswith("        ")]
    assert len(wrapped) > 2 and all(len(line) <= 110 for line in wrapped)
    assert " ".join(line.strip() for line in wrapped) == "animates 30: " + ", ".join(names)  # whole names, unbroken


MODELS = Path(__file__).resolve().parents[3] / "shared" / "models"


def skins_section(text: str) -> list[str]:
    lines = text.splitlines()
    start = lines.index(next(line for line in lines if line.startswith("skins (")))
    end = next(i for i in range(start + 1, len(lines)) if not lines[i].startswith(" "))
    return lines[start + 1 : end]


def test_each_skins_joints_are_listed_under_its_own_header(tmp_path):
    gltf = builders.walker_with_control()
    doc = builders.as_dict(gltf)
    doc["skins"][0]["name"] = "body"
    doc["skins"].append({"name": "visor", "joints": [4, 7]})  # hips and spine, as Soldier's visor has Neck, Head
    info = describe(load_asset(str(builders.save_dict(doc, gltf.binary_blob(), tmp_path, "two", "glb"))), "two.glb")
    assert [s["joint_names"] for s in info["skins"]] == [
        ["root", "foot_ik", "hips", "leg.L", "leg.R", "spine"],
        ["hips", "spine"],
    ]
    assert skins_section(format_text(info)) == [
        "  0   body                         6 joints",
        "      joints: root, foot_ik, hips, leg.L, leg.R, spine",
        "  1   visor                        2 joints",
        "      joints: hips, spine",
    ]


@pytest.mark.models
@pytest.mark.skipif(not (MODELS / "Soldier.glb").is_file(), reason=f"Soldier.glb not in {MODELS}")
def test_soldiers_mixamo_joints_are_under_the_body_skin_not_the_visor():
    info = describe(load_asset(str(MODELS / "Soldier.glb")), "Soldier.glb")
    lines = skins_section(format_text(info))
    headers = [i for i, line in enumerate(lines) if not line.startswith("      ")]
    assert [lines[i].split()[1:] for i in headers] == [
        ["vanguard_Mesh", "49", "joints"],
        ["vanguard_visor", "2", "joints"],
    ]
    body = " ".join(line.strip() for line in lines[headers[0] + 1 : headers[1]]).removeprefix("joints: ").split(", ")
    assert len(body) == 49 and body[0] == "mixamorig:Hips"
    assert lines[headers[1] + 1 :] == ["      joints: mixamorig:Neck, mixamorig:Head"]
    assert info["skins"][1]["joint_names"] == ["mixamorig:Neck", "mixamorig:Head"]
