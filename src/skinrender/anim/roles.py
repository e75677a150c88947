"""Humanoid roles (DESIGN.md section 4c): which joint of a rig is the hips, the left upper arm, ...

The roles are the VRM / Unity humanoid names. They are found by name for the common conventions,
case-insensitive, with namespaces (``mixamorig:``) and prefixes (``DEF-``, ``Bip01``, ``J_Bip_``)
stripped: a name is split into a side (``Left``/``Right`` first or last, ``l``/``r`` as a separate
word or, Poser-style, a lower-case ``l``/``r`` before a capital: ``lThigh``) and a body word
(``UpLeg``, ``thigh``, ``calf``, ``Knee``, ...) looked up in one table.

Names clash between conventions: a sided ``Shoulder`` is the clavicle in Mixamo, CMU, Rigify and
Unreal-style files but the upper arm in Biovision-style ones (``LeftShoulder``, ``LeftElbow``,
``LeftWrist``). Structure decides: it is the upper arm when no joint named as an upper arm hangs
below it and a lower arm or hand does, within two generations; else the clavicle. A rig whose only
spine joint is called ``Chest`` (Biovision) gets it as the spine. Where several joints take one
role, a skin joint wins over a bare node (FBX2glTF repeats a bone's name on its mesh node), then
the shallowest (Rigify's ``upper_arm.L.001`` twist bone lies below ``upper_arm.L``).

Pure functions of a rig's names and hierarchy; no files.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping

import numpy as np

from skinrender.asset import Nodes, Skin

__all__ = ["CHAINS", "REQUIRED", "ROLES", "chain_parent", "find_roles", "missing_roles"]

SIDES = ("left", "right")
FINGERS = ("Thumb", "Index", "Middle", "Ring", "Little")
PHALANGES = ("Proximal", "Intermediate", "Distal")
_TORSO = ("hips", "spine", "chest", "upperChest", "neck", "head")
_ARM = ("Shoulder", "UpperArm", "LowerArm", "Hand")
_LEG = ("UpperLeg", "LowerLeg", "Foot", "Toes")

# Each chain runs from the body outwards; a bone's direction is from its joint to the next role of
# its chain (DESIGN 4c). Top-down order: a role's chain parent comes before it.
CHAINS: tuple[tuple[str, ...], ...] = (
    _TORSO,
    *(tuple(side + part for part in _ARM) for side in SIDES),
    *(tuple(side + part for part in _LEG) for side in SIDES),
    *(tuple(f"{side}{finger}{p}" for p in PHALANGES) for side in SIDES for finger in FINGERS),
)
ROLES: tuple[str, ...] = tuple(role for chain in CHAINS for role in chain)
REQUIRED: tuple[str, ...] = (
    "hips",
    "spine",
    "head",
    *(side + part for side in SIDES for part in ("UpperArm", "LowerArm", "Hand", "UpperLeg", "LowerLeg", "Foot")),
)

# Body words (lower case, separators removed) -> role without its side. "shoulder" is decided by
# structure (see the module docstring); "hip" is the hips unsided and an upper leg sided.
_SIDED = {
    **dict.fromkeys(("shoulder", "clavicle", "collar"), "Shoulder"),
    **dict.fromkeys(("arm", "upperarm", "uparm", "shldr", "shldrbend", "humerus"), "UpperArm"),
    **dict.fromkeys(("forearm", "lowerarm", "lowarm", "elbow", "forearmbend", "radius"), "LowerArm"),
    **dict.fromkeys(("hand", "wrist"), "Hand"),
    **dict.fromkeys(("upleg", "upperleg", "thigh", "thighbend", "hip", "femur"), "UpperLeg"),
    **dict.fromkeys(("leg", "lowerleg", "lowleg", "shin", "calf", "knee", "tibia"), "LowerLeg"),
    **dict.fromkeys(("foot", "ankle"), "Foot"),
    **dict.fromkeys(("toebase", "toe", "toes", "toe0", "ball"), "Toes"),
}
_CENTRE = {
    **dict.fromkeys(("hips", "hip", "pelvis"), "hips"),
    **dict.fromkeys(("spine", "abdomen", "abdomenlower", "spine01"), "spine"),
    **dict.fromkeys(("chest", "spine1", "spine02", "chestlower", "abdomenupper"), "chest"),
    **dict.fromkeys(("upperchest", "spine2", "spine03", "chestupper"), "upperChest"),
    **dict.fromkeys(("neck", "neck01", "necklower"), "neck"),
    **dict.fromkeys(("head",), "head"),
}
# Rigify's deform spine is one numbered chain: DEF-spine is the pelvis, .006 the head.
_RIGIFY_SPINE = {"": "hips", "001": "spine", "002": "chest", "003": "upperChest", "004": "neck", "006": "head"}
_FINGER = {
    "thumb": "Thumb",
    "index": "Index",
    "middle": "Middle",
    "ring": "Ring",
    "pinky": "Little",
    "little": "Little",
}
_PHALANX = {"1": "Proximal", "2": "Intermediate", "3": "Distal", "proximal": "Proximal"}
_PHALANX |= {"intermediate": "Intermediate", "distal": "Distal"}
_FINGER_WORD = re.compile(r"f?(?:hand)?(thumb|index|middle|ring|pinky|little)0*(1|2|3|proximal|intermediate|distal)")
_PREFIX = re.compile(r"^(?:def-|bip0*1\b|j_bip_(?:c_)?|j_)", re.IGNORECASE)
_SIDE_FIRST = re.compile(r"^(left|right)(.+)$|^([lr])[\s_.\-](.+)$", re.IGNORECASE)
_SIDE_LAST = re.compile(r"^(.+?)(left|right)$|^(.+?)[\s_.\-]([lr])$", re.IGNORECASE)
_POSER_SIDE = re.compile(r"^([lr])(?=[A-Z])(.+)$")  # case-sensitive: lThigh, rShldr
_TWIST = re.compile(r"[.\-_]\d{3}$")  # Blender's duplicate suffix: upper_arm.L.001


def _word(text: str) -> str:
    return re.sub(r"[\s_.\-]", "", text).lower()


def _split(name: str) -> tuple[str | None, str, bool]:
    """``name`` -> (side or None, body word, whether a DEF- prefix was stripped)."""
    base = name.rsplit(":", 1)[-1].rsplit("|", 1)[-1].strip()
    rigify = base.lower().startswith("def-")
    base = _PREFIX.sub("", base).strip(" _")
    if rigify and (spine := re.fullmatch(r"spine(?:\.(\d{3}))?", base, re.IGNORECASE)):
        return None, "rigify:" + (spine[1] or ""), True
    base = _TWIST.sub("", base)
    if match := _POSER_SIDE.match(base):
        return ("left" if match[1] == "l" else "right"), _word(match[2]), rigify
    for pattern, side_group, rest_group in ((_SIDE_FIRST, (1, 3), (2, 4)), (_SIDE_LAST, (2, 4), (1, 3))):
        if match := pattern.match(base):
            side = (match[side_group[0]] or match[side_group[1]]).lower()
            rest = match[rest_group[0]] or match[rest_group[1]]
            return ("left" if side.startswith("l") else "right"), _word(rest), rigify
    return None, _word(base), rigify


def _role_of(name: str) -> str | None:
    """The role a joint name gives, before structure is looked at (``"?leftShoulder"`` when it
    may be the clavicle or the upper arm)."""
    side, word, _ = _split(name)
    if word.startswith("rigify:"):
        return _RIGIFY_SPINE.get(word.removeprefix("rigify:"))
    if side is None:
        return _CENTRE.get(word)
    if finger := _FINGER_WORD.fullmatch(word):
        return f"{side}{_FINGER[finger[1]]}{_PHALANX[finger[2]]}"
    part = _SIDED.get(word)
    if part is None:
        return None
    return f"?{side}Shoulder" if word == "shoulder" else side + part


def _descendant_within(nodes: Nodes, joint: int, below: Iterable[int], generations: int) -> bool:
    """Whether any node of ``below`` hangs under ``joint`` at most ``generations`` down."""
    for node in below:
        for _ in range(generations):
            node = int(nodes.parent[node])
            if node < 0:
                break
            if node == joint:
                return True
    return False


def find_roles(nodes: Nodes, skins: Iterable[Skin] = (), given: Mapping[str, int] | None = None) -> dict[str, int]:
    """Every role found in a rig: role name -> sorted node index, in :data:`ROLES` order.

    Parameters
    ----------
    nodes : the rig's nodes
    skins : its skins; their joints win a role over nodes that only share a joint's name
    given : roles fixed by hand (a map file); they replace what the names say, and a node given
        a role takes no other

    Returns
    -------
    dict, roles that no joint takes are absent (see :func:`missing_roles`)
    """
    in_skin = np.zeros(nodes.count, dtype=bool)
    for skin in skins:
        in_skin[skin.joints] = True
    candidates: dict[str, list[int]] = {}
    for index, name in enumerate(nodes.names):
        role = _role_of(name)
        if role is not None:
            candidates.setdefault(role, []).append(index)

    def best(found: list[int]) -> int:
        return min(found, key=lambda i: (not in_skin[i], int(nodes.depth[i]), i))

    roles = {role: best(found) for role, found in candidates.items() if not role.startswith("?")}
    for side in SIDES:
        clash = candidates.get(f"?{side}Shoulder")
        if not clash:
            continue
        joint = best(clash)
        uppers = candidates.get(side + "UpperArm", [])
        lowers = candidates.get(side + "LowerArm", []) + candidates.get(side + "Hand", [])
        if not _descendant_within(nodes, joint, uppers, nodes.count) and _descendant_within(nodes, joint, lowers, 2):
            roles[side + "UpperArm"] = joint
        else:
            roles[side + "Shoulder"] = joint
    if "spine" not in roles:  # Biovision: Hips, Chest, Neck, Head
        for fallback in ("chest", "upperChest"):
            if fallback in roles:
                roles["spine"] = roles.pop(fallback)
                break
    if given:
        taken = set(given.values())
        roles = {role: joint for role, joint in roles.items() if joint not in taken} | dict(given)
    return {role: roles[role] for role in ROLES if role in roles}


def missing_roles(roles: Mapping[str, int]) -> list[str]:
    """The required roles (:data:`REQUIRED`) that ``roles`` lacks, in role order."""
    return [role for role in REQUIRED if role not in roles]


def chain_parent(role: str, roles: Mapping[str, object]) -> str | None:
    """The nearest role above ``role`` in ``roles``: up its own chain, then where the chain hangs
    (arms from the upper chest, chest or spine, legs from the hips, fingers from the hand)."""
    chain = next(c for c in CHAINS if role in c)
    if chain is CHAINS[0]:
        hangs: list[str] = []
    elif role.endswith(_LEG):
        hangs = ["hips"]
    elif role.endswith(_ARM):
        hangs = list(_TORSO[:4])
    else:
        hangs = [("left" if role.startswith("left") else "right") + "Hand"]
    above = hangs + list(chain[: chain.index(role)])
    return next((r for r in reversed(above) if r in roles), None)
