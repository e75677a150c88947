"""In-place root motion (DESIGN.md section 4b): a walk cycle stays on the spot, its bounce is kept.

The root joint is the body's joint, the hips: the deepest skin joint under which at least
``BODY_SHARE`` of its figure's skinning weight hangs (a figure: everything under a topmost skin
joint). Each joint's weight is the sum of its skin weights over the vertices, plus the vertex
count of unskinned meshes that hang from it (RobotExpressive's parts are rigid meshes on bones).
So the body is the deepest common ancestor of the joints that deform nearly all of the mesh:
both legs' chains and the spine, not an IK control such as a foot target with few or no vertices,
whatever the clips animate. ``--root-joint`` / ``root_joint`` name another.

In place, the root's world x and z (y is up) are replaced by those it has when the stack is
evaluated with every clip at its first key time. The shift moves the root's whole figure, so the
pose itself is unchanged: feet and IK controls beside the hips move with the body.
"""

from __future__ import annotations

import difflib
import itertools
from collections.abc import Iterable

import numpy as np

from skinrender.anim.hierarchy import subtree_mask
from skinrender.asset import Asset, Nodes, Skin

__all__ = ["BODY_SHARE", "body_joint", "figure_root", "joint_weights", "pin_root", "skin_joint_named"]

BODY_SHARE = 0.9  # of a figure's weight: the hips carry all of it; a spine or one leg far less


def _skin_joints(nodes: Nodes, skins: Iterable[Skin]) -> np.ndarray:
    joints = np.zeros(nodes.count, dtype=bool)
    for skin in skins:
        joints[skin.joints] = True
    return joints


def _levels(nodes: Nodes) -> list[tuple[int, int]]:
    """(start, stop) of each depth level below the roots, top down (nodes are sorted by depth)."""
    bounds = np.searchsorted(nodes.depth, np.arange(1, int(np.max(nodes.depth, initial=0)) + 2))
    return list(itertools.pairwise(bounds))


def _tops(nodes: Nodes, joints: np.ndarray) -> np.ndarray:
    """(N,) int: each node's topmost skin-joint ancestor (itself included), -1 for none."""
    index = np.arange(nodes.count)
    top = np.where(joints, index, -1)
    for start, stop in _levels(nodes):
        above = top[nodes.parent[start:stop]]
        top[start:stop] = np.where(above >= 0, above, top[start:stop])
    return top


def joint_weights(asset: Asset) -> np.ndarray:
    """(N,) float64: per node, the skinning weight it carries over every drawn vertex.

    A skinned vertex gives each joint its weight; a vertex of an unskinned mesh gives 1 to the
    nearest skin joint at or above its node (none when no joint is above it).
    """
    nodes = asset.nodes
    joints = _skin_joints(nodes, asset.skins)
    index = np.arange(nodes.count)
    nearest = np.where(joints, index, -1)
    for start, stop in _levels(nodes):
        nearest[start:stop] = np.where(joints[start:stop], index[start:stop], nearest[nodes.parent[start:stop]])
    weights = np.zeros(nodes.count)
    for instance in asset.instances:
        for primitive in asset.meshes[instance.mesh].primitives:
            if instance.skin is not None and primitive.joints is not None and primitive.weights is not None:
                owners = asset.skins[instance.skin].joints[primitive.joints.astype(np.int64)]
                weights += np.bincount(owners.ravel(), primitive.weights.ravel(), minlength=nodes.count)
            elif nearest[instance.node] >= 0:
                weights[nearest[instance.node]] += primitive.vertex_count
    return weights


def body_joint(asset: Asset) -> int | None:
    """Sorted index of the body's joint (the module docstring's rule), or None without skins.

    With several figures, the heaviest one's; with no weights at all, the first topmost joint.
    """
    nodes = asset.nodes
    joints = _skin_joints(nodes, asset.skins)
    if not joints.any():
        return None
    under = joint_weights(asset)  # becomes each node's subtree weight, deepest level first
    for start, stop in reversed(_levels(nodes)):
        np.add.at(under, nodes.parent[start:stop], under[start:stop])
    top = _tops(nodes, joints)
    tops = np.flatnonzero(joints & (top == np.arange(nodes.count)))
    figure = int(tops[np.argmax(under[tops])])  # argmax: the first of equals
    if under[figure] <= 0.0:
        return figure
    body = np.flatnonzero(joints & (top == figure) & (under >= BODY_SHARE * under[figure]))
    return int(body[np.argmax(nodes.depth[body])])  # a chain (no two siblings hold 90 %): one deepest


def figure_root(nodes: Nodes, skins: Iterable[Skin], joint: int) -> int:
    """The topmost skin joint at or above ``joint``: the figure in-place root motion shifts."""
    top = int(_tops(nodes, _skin_joints(nodes, skins))[joint])
    return top if top >= 0 else joint


def skin_joint_named(nodes: Nodes, skins: Iterable[Skin], name: str) -> int:
    """Sorted index of the skin joint called ``name`` (the first of that name).

    Raises ValueError, naming close joint names, when no skin joint is called that.
    """
    joints = np.flatnonzero(_skin_joints(nodes, skins))
    found = [int(j) for j in joints if nodes.names[j] == name]
    if found:
        return found[0]
    known = list(dict.fromkeys(nodes.names[j] for j in joints))
    if not known:
        raise ValueError("the model has no skin, so no joint to hold in place")
    close = difflib.get_close_matches(name, known, n=3, cutoff=0.5)
    close += [k for k in known if name.lower() in k.lower() and k not in close][: 3 - len(close)]
    hint = f"did you mean {', '.join(close)}? " if close else ""
    raise ValueError(f"no skin joint is called {name!r}; {hint}`skinrender info` lists each skin's joints")


def pin_root(world: np.ndarray, reference: np.ndarray, nodes: Nodes, root: int, figure: int) -> np.ndarray:
    """World matrices with the root's horizontal travel removed.

    Parameters
    ----------
    world : (F, N, 4, 4) float64, the evaluated pose's world matrices
    reference : (F, N, 4, 4) float64, world matrices of the stack with every clip at its first key
    root : sorted index of the root joint
    figure : sorted index of the node whose subtree moves with it (:func:`figure_root`)

    Returns
    -------
    (F, N, 4, 4) float64, a new array: the figure shifted in x and z so that the root's x and z
    equal the reference's; y (vertical motion) untouched
    """
    shift = np.zeros((world.shape[0], 3))
    shift[:, [0, 2]] = reference[:, root, [0, 2], 3] - world[:, root, [0, 2], 3]
    moved = np.flatnonzero(subtree_mask(nodes, np.array([figure])))
    out = world.copy()
    translation = out[..., :3, 3]  # a view: (F, N, 3)
    translation[:, moved] += shift[:, None, :]
    return out
