"""Which way a motion-capture rig is up, and the rotation that stands it on +Y (DESIGN 4c, "Up").

A BVH file's up is the signed axis nearest the direction from the hips to the head: at rest, and
(separately) over its motion, the mean of that direction over the clip's frames, because Blender
and many suits export Z-up motion over a Y-up or Z-up rest. Each is turned onto +Y by the shortest
rotation. The retargeting code and the generated figure use the same functions.
"""

from __future__ import annotations

import numpy as np

from skinrender.asset import Asset, Clip, Nodes
from skinrender.maths import quat

__all__ = ["chain", "head_joint", "level_runs", "motion_direction", "rest_direction", "rest_positions", "up_rotation"]

_Y = np.array([0.0, 1.0, 0.0])


def up_rotation(direction: np.ndarray) -> np.ndarray:
    """(4,) quaternion: the shortest rotation taking the signed axis nearest ``direction`` onto +Y.

    +Y gives the identity, -Y a half turn about +X (there is no shortest one: X is kept), and
    +-X, +-Z a quarter turn about the axis perpendicular to both. A zero direction gives the identity.
    """
    direction = np.asarray(direction, dtype=np.float64)
    if not np.any(direction):
        return quat.identity()
    k = int(np.argmax(np.abs(direction)))
    axis = np.zeros(3)
    axis[k] = np.sign(direction[k])
    if axis[1] == 1.0:
        return quat.identity()
    if axis[1] == -1.0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    about = np.cross(axis, _Y)
    return np.concatenate([about * np.sin(np.pi / 4), [np.cos(np.pi / 4)]])


def head_joint(nodes: Nodes) -> int | None:
    """Sorted index of the head, by name (``Head``, ``mixamorig:Head``, ``Bip01 Head``, ``DEF-head``:
    a name that is or ends in "head", case-insensitive), or None."""
    names = [name.rsplit(":", 1)[-1].rsplit("|", 1)[-1].lower() for name in nodes.names]
    exact = [i for i, name in enumerate(names) if name == "head"]
    ending = [i for i, name in enumerate(names) if name.endswith("head")]
    found = exact or ending
    return found[0] if found else None


def chain(nodes: Nodes, tip: int) -> list[int]:
    """Sorted indices from the root of ``tip``'s tree down to ``tip``."""
    path = [tip]
    while nodes.parent[path[-1]] >= 0:
        path.append(int(nodes.parent[path[-1]]))
    return path[::-1]


def rest_positions(nodes: Nodes) -> np.ndarray:
    """(N, 3) float64 world positions of the rest pose (its rest TRS), one step per depth level."""
    world = np.array(nodes.matrix)
    for start, stop in level_runs(nodes):
        world[start:stop] = world[nodes.parent[start:stop]] @ world[start:stop]
    return world[:, :3, 3]


def level_runs(nodes: Nodes) -> list[tuple[int, int]]:
    """(start, stop) of each depth level below the roots: nodes are sorted by depth, so each level
    is one contiguous run (a slice, not an index array: a deep chain stays linear)."""
    bounds = np.searchsorted(nodes.depth, np.arange(1, int(np.max(nodes.depth, initial=0)) + 2))
    return list(zip(bounds[:-1].tolist(), bounds[1:].tolist()))


def rest_direction(nodes: Nodes, hips: int, head: int) -> np.ndarray:
    """(3,) unit direction from ``hips`` to ``head`` at rest (zero when they coincide)."""
    world = rest_positions(nodes)
    return _unit(world[head] - world[hips])


def motion_direction(asset: Asset, clip: Clip, hips: int, head: int) -> np.ndarray:
    """(3,) the mean over the clip's keys of the unit direction from ``hips`` to ``head``.

    Reads the keys themselves, so every channel on the chain must share its key times, as the
    channels of a BVH clip do (one key per frame); the chain is posed from the root of ``head``'s
    tree, with the rest TRS where the clip does not animate a node (scale is taken as 1: BVH has none).
    """
    nodes = asset.nodes
    keys = {(c.node, c.path): c.values for c in clip.channels}
    count = max((len(c.times) for c in clip.channels), default=1)
    rotation = np.broadcast_to(quat.identity(), (count, 4))
    position = np.zeros((count, 3))
    at: dict[int, np.ndarray] = {}
    for node in chain(nodes, head):
        t = keys.get((node, "translation"), nodes.translation[node][None])
        position = position + quat.rotate(rotation, t)
        rotation = quat.multiply(rotation, keys.get((node, "rotation"), nodes.rotation[node][None]))
        at[node] = position
    if hips not in at:
        raise ValueError(f"{nodes.names[hips]!r} is not above {nodes.names[head]!r} in the hierarchy")
    return _unit(np.mean(_unit(at[head] - at[hips]), axis=0))


def _unit(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, length, out=np.zeros_like(v), where=length > 0)
