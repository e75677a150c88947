"""Role map files and the roles of the two rigs a retargeted clip joins (DESIGN.md section 4c).

A map file (``--retarget MAP.toml``, ``retarget = "MAP.toml"`` in timeline entries, layers and
manifests) gives roles by hand, over what the names say::

    [roles]
    hips = "Bip01 Pelvis"
    leftUpperArm = "Bip01 L UpperArm"

Each joint name is looked up in both rigs (the clip's and the model's) and sets the role in the
rig that has it; a role name that is not a humanoid role, or a joint that neither rig has, is an
error naming it.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Iterable, Mapping

from skinrender.anim.roles import REQUIRED, ROLES, find_roles, missing_roles
from skinrender.asset import Nodes, Skin
from skinrender.errors import TimelineError
from skinrender.inputs import read_regular, refusal
from skinrender.limits import Limits

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = [
    "MAP_FILE_BYTES",
    "check_map_joints",
    "is_humanoid",
    "missing_hint",
    "read_role_map",
    "require_roles",
    "rig_roles",
]

MAP_FILE_BYTES = 1024**2  # a map names at most a few hundred joints


def missing_hint(missing: Iterable[str]) -> str:
    """How to supply missing roles: the map-file fix, with the first missing role as the example."""
    first = next(iter(missing), REQUIRED[0])
    return (
        "roles are found by name (Mixamo, CMU and Biovision BVH, Poser, Unreal, Rigify DEF-, VRM); "
        f'give the others in a map file, [roles] {first} = "JOINT NAME", and pass it as '
        '--retarget MAP.toml (retarget = "MAP.toml" in a timeline entry or manifest)'
    )


def read_role_map(path: str, limits: Limits) -> dict[str, str]:
    """The ``[roles]`` table of a map file: role -> joint name.

    Raises TimelineError (exit 2) for a file that cannot be read, is not TOML, holds other keys,
    or names a role that is not a humanoid role.
    """
    try:
        bounded = dataclasses.replace(limits, max_file_bytes=min(limits.max_file_bytes, MAP_FILE_BYTES))
        data = read_regular(path, bounded, shown=path, where="role map size")
        table = tomllib.loads(data.decode("utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise TimelineError(f"{path}: cannot read the role map: {exc}") from exc
    except ValueError as exc:  # TOMLDecodeError is a ValueError, as is a number too long to read
        raise TimelineError(f"{path}: cannot read the role map: {refusal(exc)}") from exc
    if set(table) != {"roles"} or not isinstance(table["roles"], dict):
        raise TimelineError(
            f'{path}: a role map holds one [roles] table (role = "joint name"), found {sorted(table) or "nothing"}'
        )
    roles = table["roles"]
    unknown = sorted(set(roles) - set(ROLES))
    if unknown:
        raise TimelineError(
            f"{path}: [roles]: {', '.join(map(repr, unknown))} not humanoid role(s); the roles are "
            f"{', '.join(ROLES[:28])}, and the fingers ({{left,right}}{{Thumb,Index,Middle,Ring,Little}}"
            "{Proximal,Intermediate,Distal})"
        )
    for role, joint in roles.items():
        if not isinstance(joint, str) or not joint:
            raise TimelineError(f"{path}: [roles] {role}: expected a joint name (a string), got {joint!r}")
    return dict(roles)


def check_map_joints(path: str, roles: Mapping[str, str], rigs: Iterable[tuple[str, Nodes]]) -> None:
    """TimelineError naming the map's joints that none of ``rigs`` (label, nodes) has."""
    rigs = list(rigs)
    absent = [f"{role} = {joint!r}" for role, joint in roles.items() if all(joint not in n.names for _, n in rigs)]
    if absent:
        raise TimelineError(
            f"{path}: [roles]: no joint of {' or '.join(label for label, _ in rigs)} is named as in "
            f"{', '.join(absent)}; `skinrender info` lists each rig's joints"
        )


def rig_roles(nodes: Nodes, skins: Iterable[Skin], given: Mapping[str, str]) -> dict[str, int]:
    """The roles of one rig (:func:`~skinrender.anim.roles.find_roles`), the map's joints this
    rig has set by hand (a name held by several nodes: the skin joint, then the shallowest)."""
    skins = tuple(skins)
    in_skin = {int(j) for skin in skins for j in skin.joints}
    preferred = {}
    for role, joint in given.items():
        found = [i for i, name in enumerate(nodes.names) if name == joint]
        if found:
            preferred[role] = min(found, key=lambda i: (i not in in_skin, int(nodes.depth[i]), i))
    return find_roles(nodes, skins, preferred)


def is_humanoid(roles: Mapping[str, int]) -> bool:
    """Whether a rig looks humanoid at all (its hips and head found): ``auto`` plays the clips
    of a rig that does not by node name, as before retargeting existed."""
    return "hips" in roles and "head" in roles


def require_roles(roles: Mapping[str, int], label: str, what: str) -> None:
    """TimelineError (exit 2) naming the required roles ``roles`` lacks; ``label`` is the rig's
    file and ``what`` the clip being retargeted."""
    missing = missing_roles(roles)
    if missing:
        raise TimelineError(
            f"{label}: cannot retarget {what}: no joint found for the required role(s) "
            f"{', '.join(missing)}; {missing_hint(missing)}"
        )
