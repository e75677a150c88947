"""Humanoid roles found by name for each convention DESIGN 4c lists, the CMU / Biovision
``LeftShoulder`` clash decided by structure, map-file overrides, and what `info` shows."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from fixtures import builders
from fixtures.humanoids import MIXAMO, humanoid
from skinrender.anim.roles import REQUIRED, find_roles, missing_roles
from skinrender.asset import Nodes, Skin


def rig(tree: str) -> Nodes:
    """Nodes from an indented outline, one joint a line, two spaces a level (parents first)."""
    names, parents, depths, stack = [], [], [], []
    for line in tree.strip("\n").splitlines():
        depth = (len(line) - len(line.lstrip())) // 2
        del stack[depth:]
        names.append(line.strip())
        parents.append(stack[-1] if stack else -1)
        depths.append(depth)
        stack.append(len(names) - 1)
    order = np.argsort(depths, kind="stable")  # the Asset's order: by depth, roots first
    where = np.empty(len(order), dtype=np.int32)
    where[order] = np.arange(len(order))
    n = len(names)
    return Nodes(
        names=tuple(names[i] for i in order),
        parent=np.array([where[parents[i]] if parents[i] >= 0 else -1 for i in order], dtype=np.int32),
        depth=np.array([depths[i] for i in order], dtype=np.int32),
        gltf_index=order.astype(np.int32),
        sorted_index=where,
        translation=np.zeros((n, 3)),
        rotation=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
        scale=np.ones((n, 3)),
        matrix=np.tile(np.eye(4), (n, 1, 1)),
        has_matrix=np.zeros(n, dtype=bool),
        in_scene=np.ones(n, dtype=bool),
        weight_offset=np.zeros(n, dtype=np.int32),
        weight_count=np.zeros(n, dtype=np.int32),
        rest_weights=np.zeros(0),
    )


def named(nodes: Nodes, roles: dict[str, int]) -> dict[str, str]:
    return {role: nodes.names[i] for role, i in roles.items()}


def _limbs(upper_arm, lower_arm, hand, upper_leg, lower_leg, foot, side_l, side_r):
    return {
        "leftUpperArm": upper_arm.format(s=side_l),
        "leftLowerArm": lower_arm.format(s=side_l),
        "leftHand": hand.format(s=side_l),
        "rightUpperArm": upper_arm.format(s=side_r),
        "rightLowerArm": lower_arm.format(s=side_r),
        "rightHand": hand.format(s=side_r),
        "leftUpperLeg": upper_leg.format(s=side_l),
        "leftLowerLeg": lower_leg.format(s=side_l),
        "leftFoot": foot.format(s=side_l),
        "rightUpperLeg": upper_leg.format(s=side_r),
        "rightLowerLeg": lower_leg.format(s=side_r),
        "rightFoot": foot.format(s=side_r),
    }


MIXAMO_TREE = """
Armature
  mixamorig:Hips
    mixamorig:Spine
      mixamorig:Spine1
        mixamorig:Spine2
          mixamorig:Neck
            mixamorig:Head
              mixamorig:HeadTop_End
          mixamorig:LeftShoulder
            mixamorig:LeftArm
              mixamorig:LeftForeArm
                mixamorig:LeftHand
                  mixamorig:LeftHandIndex1
                    mixamorig:LeftHandIndex2
          mixamorig:RightShoulder
            mixamorig:RightArm
              mixamorig:RightForeArm
                mixamorig:RightHand
    mixamorig:LeftUpLeg
      mixamorig:LeftLeg
        mixamorig:LeftFoot
          mixamorig:LeftToeBase
    mixamorig:RightUpLeg
      mixamorig:RightLeg
        mixamorig:RightFoot
          mixamorig:RightToeBase
"""
# CMU: LeftShoulder is the clavicle, LeftArm the upper arm; LowerBack and Neck1 take no role.
CMU_TREE = """
Hips
  LHipJoint
    LeftUpLeg
      LeftLeg
        LeftFoot
          LeftToeBase
  RHipJoint
    RightUpLeg
      RightLeg
        RightFoot
          RightToeBase
  LowerBack
    Spine
      Spine1
        Neck
          Neck1
            Head
        LeftShoulder
          LeftArm
            LeftForeArm
              LeftHand
        RightShoulder
          RightArm
            RightForeArm
              RightHand
"""
# Biovision style: LeftShoulder is the upper arm (its child is the elbow), LeftCollar the clavicle,
# and the one spine joint is called Chest.
BIOVISION_TREE = """
Hips
  LeftHip
    LeftKnee
      LeftAnkle
  RightHip
    RightKnee
      RightAnkle
  Chest
    Neck
      Head
    LeftCollar
      LeftShoulder
        LeftElbow
          LeftWrist
    RightCollar
      RightShoulder
        RightElbow
          RightWrist
"""
# Biovision without collars: the shoulder is still the upper arm.
BIOVISION_BARE_TREE = """
Hips
  LeftHip
    LeftKnee
      LeftAnkle
  RightHip
    RightKnee
      RightAnkle
  Chest
    Neck
      Head
    LeftShoulder
      LeftElbow
        LeftWrist
    RightShoulder
      RightElbow
        RightWrist
"""
POSER_TREE = """
Figure
  hip
    abdomen
      chest
        neck
          head
        lCollar
          lShldr
            lForeArm
              lHand
        rCollar
          rShldr
            rForeArm
              rHand
    lThigh
      lShin
        lFoot
          lToe
    rThigh
      rShin
        rFoot
          rToe
"""
UNREAL_TREE = """
root
  pelvis
    spine_01
      spine_02
        spine_03
          neck_01
            head
          clavicle_l
            upperarm_l
              upperarm_twist_01_l
              lowerarm_l
                hand_l
          clavicle_r
            upperarm_r
              lowerarm_r
                hand_r
    thigh_l
      calf_l
        foot_l
          ball_l
    thigh_r
      calf_r
        foot_r
          ball_r
"""
RIGIFY_TREE = """
rig
  DEF-spine
    DEF-spine.001
      DEF-spine.002
        DEF-spine.003
          DEF-spine.004
            DEF-spine.005
              DEF-spine.006
          DEF-shoulder.L
            DEF-upper_arm.L
              DEF-upper_arm.L.001
                DEF-forearm.L
                  DEF-forearm.L.001
                    DEF-hand.L
          DEF-shoulder.R
            DEF-upper_arm.R
              DEF-upper_arm.R.001
                DEF-forearm.R
                  DEF-forearm.R.001
                    DEF-hand.R
    DEF-thigh.L
      DEF-thigh.L.001
        DEF-shin.L
          DEF-shin.L.001
            DEF-foot.L
              DEF-toe.L
    DEF-thigh.R
      DEF-thigh.R.001
        DEF-shin.R
          DEF-shin.R.001
            DEF-foot.R
              DEF-toe.R
"""
VRM_TREE = """
Root
  J_Bip_C_Hips
    J_Bip_C_Spine
      J_Bip_C_Chest
        J_Bip_C_UpperChest
          J_Bip_C_Neck
            J_Bip_C_Head
          J_Bip_L_Shoulder
            J_Bip_L_UpperArm
              J_Bip_L_LowerArm
                J_Bip_L_Hand
                  J_Bip_L_Thumb1
          J_Bip_R_Shoulder
            J_Bip_R_UpperArm
              J_Bip_R_LowerArm
                J_Bip_R_Hand
    J_Bip_L_UpperLeg
      J_Bip_L_LowerLeg
        J_Bip_L_Foot
          J_Bip_L_ToeBase
    J_Bip_R_UpperLeg
      J_Bip_R_LowerLeg
        J_Bip_R_Foot
          J_Bip_R_ToeBase
"""
# The VRM humanoid bone names themselves, as some exporters name the nodes.
VRM_ROLE_NAMES_TREE = "\n".join(
    "  " * d + name
    for d, name in [
        (0, "hips"),
        (1, "spine"),
        (2, "chest"),
        (3, "neck"),
        (4, "head"),
        (3, "leftShoulder"),
        (4, "leftUpperArm"),
        (5, "leftLowerArm"),
        (6, "leftHand"),
        (3, "rightShoulder"),
        (4, "rightUpperArm"),
        (5, "rightLowerArm"),
        (6, "rightHand"),
        (1, "leftUpperLeg"),
        (2, "leftLowerLeg"),
        (3, "leftFoot"),
        (1, "rightUpperLeg"),
        (2, "rightLowerLeg"),
        (3, "rightFoot"),
    ]
)

CONVENTIONS = {
    "mixamo": (
        MIXAMO_TREE,
        {"hips": "mixamorig:Hips", "spine": "mixamorig:Spine", "chest": "mixamorig:Spine1"}
        | {"upperChest": "mixamorig:Spine2", "neck": "mixamorig:Neck", "head": "mixamorig:Head"}
        | {"leftShoulder": "mixamorig:LeftShoulder", "leftToes": "mixamorig:LeftToeBase"}
        | {"leftIndexProximal": "mixamorig:LeftHandIndex1", "leftIndexIntermediate": "mixamorig:LeftHandIndex2"}
        | _limbs(
            "mixamorig:{s}Arm",
            "mixamorig:{s}ForeArm",
            "mixamorig:{s}Hand",
            "mixamorig:{s}UpLeg",
            "mixamorig:{s}Leg",
            "mixamorig:{s}Foot",
            "Left",
            "Right",
        ),
    ),
    "cmu": (
        CMU_TREE,
        {"hips": "Hips", "spine": "Spine", "chest": "Spine1", "neck": "Neck", "head": "Head"}
        | {"leftShoulder": "LeftShoulder", "rightShoulder": "RightShoulder", "leftToes": "LeftToeBase"}
        | _limbs("{s}Arm", "{s}ForeArm", "{s}Hand", "{s}UpLeg", "{s}Leg", "{s}Foot", "Left", "Right"),
    ),
    "biovision": (
        BIOVISION_TREE,
        {"hips": "Hips", "spine": "Chest", "neck": "Neck", "head": "Head"}
        | {"leftShoulder": "LeftCollar", "rightShoulder": "RightCollar"}
        | _limbs("{s}Shoulder", "{s}Elbow", "{s}Wrist", "{s}Hip", "{s}Knee", "{s}Ankle", "Left", "Right"),
    ),
    "biovision without collars": (
        BIOVISION_BARE_TREE,
        {"hips": "Hips", "spine": "Chest", "neck": "Neck", "head": "Head"}
        | _limbs("{s}Shoulder", "{s}Elbow", "{s}Wrist", "{s}Hip", "{s}Knee", "{s}Ankle", "Left", "Right"),
    ),
    "poser": (
        POSER_TREE,
        {"hips": "hip", "spine": "abdomen", "chest": "chest", "neck": "neck", "head": "head"}
        | {"leftShoulder": "lCollar", "rightShoulder": "rCollar", "leftToes": "lToe", "rightToes": "rToe"}
        | _limbs("{s}Shldr", "{s}ForeArm", "{s}Hand", "{s}Thigh", "{s}Shin", "{s}Foot", "l", "r"),
    ),
    "unreal": (
        UNREAL_TREE,
        {"hips": "pelvis", "spine": "spine_01", "chest": "spine_02", "upperChest": "spine_03"}
        | {"neck": "neck_01", "head": "head", "leftShoulder": "clavicle_l", "leftToes": "ball_l"}
        | _limbs("upperarm_{s}", "lowerarm_{s}", "hand_{s}", "thigh_{s}", "calf_{s}", "foot_{s}", "l", "r"),
    ),
    "rigify": (
        RIGIFY_TREE,
        {"hips": "DEF-spine", "spine": "DEF-spine.001", "chest": "DEF-spine.002", "upperChest": "DEF-spine.003"}
        | {"neck": "DEF-spine.004", "head": "DEF-spine.006", "leftShoulder": "DEF-shoulder.L"}
        | {"leftToes": "DEF-toe.L"}
        | _limbs(
            "DEF-upper_arm.{s}",
            "DEF-forearm.{s}",
            "DEF-hand.{s}",
            "DEF-thigh.{s}",
            "DEF-shin.{s}",
            "DEF-foot.{s}",
            "L",
            "R",
        ),
    ),
    "vrm": (
        VRM_TREE,
        {"hips": "J_Bip_C_Hips", "spine": "J_Bip_C_Spine", "chest": "J_Bip_C_Chest"}
        | {"upperChest": "J_Bip_C_UpperChest", "neck": "J_Bip_C_Neck", "head": "J_Bip_C_Head"}
        | {"leftShoulder": "J_Bip_L_Shoulder", "leftToes": "J_Bip_L_ToeBase", "leftThumbProximal": "J_Bip_L_Thumb1"}
        | _limbs(
            "J_Bip_{s}_UpperArm",
            "J_Bip_{s}_LowerArm",
            "J_Bip_{s}_Hand",
            "J_Bip_{s}_UpperLeg",
            "J_Bip_{s}_LowerLeg",
            "J_Bip_{s}_Foot",
            "L",
            "R",
        ),
    ),
    "vrm role names": (
        VRM_ROLE_NAMES_TREE,
        {r: r for r in ("hips", "spine", "chest", "neck", "head", "leftShoulder", "rightShoulder")}
        | _limbs("{s}UpperArm", "{s}LowerArm", "{s}Hand", "{s}UpperLeg", "{s}LowerLeg", "{s}Foot", "left", "right"),
    ),
}


@pytest.mark.parametrize("convention", list(CONVENTIONS))
def test_roles_are_found_by_name_for_each_convention(convention):
    tree, expected = CONVENTIONS[convention]
    nodes = rig(tree)
    found = named(nodes, find_roles(nodes))
    for role, joint in expected.items():
        assert found.get(role) == joint, (role, found.get(role), joint)
    assert missing_roles(find_roles(nodes)) == []


def test_names_are_case_insensitive_and_namespaces_are_stripped():
    nodes = rig(MIXAMO_TREE.replace("mixamorig:", "Character1:").upper())
    found = named(nodes, find_roles(nodes))
    assert found["leftUpperArm"] == "CHARACTER1:LEFTARM" and found["leftShoulder"] == "CHARACTER1:LEFTSHOULDER"


def test_the_left_shoulder_clash_is_decided_by_structure():
    cmu, bvh = rig(CMU_TREE), rig(BIOVISION_BARE_TREE)
    assert named(cmu, find_roles(cmu))["leftShoulder"] == "LeftShoulder"  # the clavicle: LeftArm hangs below
    assert named(cmu, find_roles(cmu))["leftUpperArm"] == "LeftArm"
    assert named(bvh, find_roles(bvh))["leftUpperArm"] == "LeftShoulder"  # the upper arm: the elbow is its child
    assert "leftShoulder" not in find_roles(bvh)


def test_a_skin_joint_wins_a_role_over_a_node_that_repeats_its_name():
    nodes = rig("Scene\n  Hips\n  Armature\n    Hips\n      Spine")
    deep = nodes.names.index("Spine") - 1  # the second "Hips", in the skin
    skin = Skin("s", np.array([deep, nodes.names.index("Spine")], dtype=np.int32), np.tile(np.eye(4), (2, 1, 1)))
    assert find_roles(nodes, [skin])["hips"] == deep
    assert find_roles(nodes)["hips"] != deep  # without the skin: the shallowest


def test_given_roles_replace_what_the_names_say():
    nodes = rig(CMU_TREE)
    given = {"spine": nodes.names.index("LowerBack"), "leftHand": nodes.names.index("LeftForeArm")}
    found = named(nodes, find_roles(nodes, given=given))
    assert found["spine"] == "LowerBack" and found["leftHand"] == "LeftForeArm"
    assert "leftLowerArm" not in found  # a joint given a role takes no other


def test_missing_roles_are_listed_in_role_order():
    nodes = rig(CMU_TREE.replace("LeftHand", "LeftPaw").replace("Head", "Skull"))
    assert missing_roles(find_roles(nodes)) == ["head", "leftHand"]
    assert set(REQUIRED) >= {"hips", "spine", "head", "leftFoot", "rightHand"}


def test_info_shows_the_roles_found_or_the_missing_ones_and_the_fix(tmp_path):
    full = builders.save(humanoid(MIXAMO), tmp_path, "full")
    handless = builders.save(humanoid({r: n for r, n in MIXAMO.items() if r != "rightHand"}), tmp_path, "handless")

    def info(path, *extra):
        run = subprocess.run(
            [sys.executable, "-m", "skinrender", "info", str(path), *extra], capture_output=True, text=True, timeout=120
        )
        assert run.returncode == 0, run.stderr
        return run.stdout

    data = json.loads(info(full, "--json"))["roles"]
    assert data["found"]["leftUpperArm"] == "mixamorig:LeftArm" and data["missing"] == []
    assert data["how_to_supply"] is None
    text = info(full)
    assert "humanoid roles (21 found, for --retarget): hips = mixamorig:Hips" in text
    data = json.loads(info(handless, "--json"))["roles"]
    assert data["missing"] == ["rightHand"] and '[roles] rightHand = "JOINT NAME"' in data["how_to_supply"]
    assert "missing required roles: rightHand;" in info(handless)
