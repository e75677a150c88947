"""Retargeting (DESIGN.md section 4c): a clip of one humanoid rig turned into a clip of another.

The result is an ordinary :class:`~skinrender.asset.Clip` on the *target's* nodes, so every
timeline feature (blends, layers and masks by the target's joint names, root motion, from/to,
loop modes) plays it unchanged. It is keyed at the source's key times (the union over its
channels; a BVH clip's frames), LINEAR, one rotation channel per mapped joint and a translation
channel for the hips; joints without a role are not animated, so they keep their rest TRS.

At those K key times, all at once (loops run over hierarchy levels and roles' set-up, never over
keys): the source is sampled and posed (as quaternions and positions level by level where its
scales are uniform, else from world matrices), and for each role r with source joint s
and target joint g, with W world rotations (the world matrix's rotation, orthonormalised) and 0
the rest pose::

    W_g(t) = Y * W_s(t) * W_s0^-1 * Y^-1 * A_r * W_g0

``Y`` turns the source's forward (from its upper legs) onto the target's about +Y; ``A_r`` is the
shortest arc from the target's rest direction of bone r (g to the next role down its chain) onto
``Y`` times the source's (a role without a next role takes its chain parent's). So every mapped
bone points where the source bone points, whatever the rigs' local axes and rest poses. The
local rotation is ``W_parent(t)^-1 * W_g(t)``, the parent's world rotation at t found level by
level (unmapped joints between roles ride rigidly with their parent). The hips' world position is
``ground_g + k * (y_s(t) - ground_s)`` high and ``xz_g0 + k * Y (xz_s(t) - xz_s(t_first))``
across, with ``k`` the ratio of the hips' rest heights above the lowest foot or toe joint
(target / source): units need no setting. A source whose up is not +Y (BVH) gives the rotations
``up_rest`` and ``up_motion`` that turn it onto +Y. Unmapped source joints contribute nothing: a
bone whose joints have an animated joint without a role between them (CMU's ``Neck1``) follows
its upper joint only. Which clips are retargeted, and the roles of each rig, are decided by
``skinrender.timeline_spec`` and ``skinrender.rolemap``; the roles by ``skinrender.anim.roles``.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping

import numpy as np

from skinrender.anim.hierarchy import local_to_model
from skinrender.anim.pose import LocalPose
from skinrender.anim.roles import CHAINS, chain_parent
from skinrender.anim.sample import rest_pose, sample_clip
from skinrender.asset import Channel, Clip, Nodes
from skinrender.maths import quat
from skinrender.maths.transform import trs_to_matrix

__all__ = ["REST_TOLERANCE_DEGREES", "retarget_clip", "same_rig", "world_rotations"]

REST_TOLERANCE_DEGREES = 10.0  # rest world rotations of shared joints within this: the same rig
_FEET = ("leftFoot", "rightFoot", "leftToes", "rightToes")
_SHORTEST = 1e-9  # bones shorter than this (relative to the rig's hips height) have no direction
_UP = np.array([0.0, 1.0, 0.0])


def world_rotations(world: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) of the rotation part of world matrices (..., 4, 4).

    Each column of the 3x3 block is divided by its length (an armature at scale 0.01) and the
    quaternion of the result normalised: the rotation itself for any scale that is uniform per
    node, the nearest one to rounding for a little shear. A mirrored block (negative determinant)
    gives the rotation of its reflection through the x axis.
    """
    basis = world[..., :3, :3] / np.linalg.norm(world[..., :3, :3], axis=-2, keepdims=True)
    mirrored = np.einsum("...i,...i->...", np.cross(basis[..., :, 0], basis[..., :, 1]), basis[..., :, 2]) < 0.0
    if np.any(mirrored):
        basis = np.where(mirrored[..., None, None], basis * np.array([-1.0, 1.0, 1.0]), basis)
    return quat.from_matrix(basis)


def _posed(nodes: Nodes, pose: LocalPose, which: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World rotations (F, len(which), 4) of the nodes ``which`` and positions (F, N, 3) of every node.

    Where every scale is uniform and positive and every ``matrix`` node is plain TRS (as rigs
    are; float32 files round 0.01 to within 1e-5 of it), they are composed as quaternions level by
    level, at a fraction of the cost of 4x4 world matrices; otherwise they come from the world
    matrices (:func:`world_rotations`).
    """
    scale = pose.scale
    fixed = np.flatnonzero(nodes.has_matrix & ~pose.animated)
    plain = np.allclose(
        trs_to_matrix(nodes.translation[fixed], nodes.rotation[fixed], nodes.scale[fixed]), nodes.matrix[fixed]
    )
    if not (plain and np.all(scale > 0.0) and np.allclose(scale, scale[..., :1], rtol=1e-5, atol=0.0)):
        world = local_to_model(nodes, pose)
        return world_rotations(world[:, which]), world[..., :3, 3]
    rotation, position = quat.normalize(pose.rotation), pose.translation.copy()
    size = scale[..., 0].copy()  # (F, N): each node's world scale
    bounds = np.searchsorted(nodes.depth, np.arange(1, int(np.max(nodes.depth, initial=0)) + 2))
    for start, stop in itertools.pairwise(bounds):  # parents precede children: one level at a time
        up = nodes.parent[start:stop]
        position[:, start:stop] = position[:, up] + size[:, up, None] * quat.rotate(
            rotation[:, up], position[:, start:stop]
        )
        rotation[:, start:stop] = quat.multiply(rotation[:, up], rotation[:, start:stop])
        size[:, start:stop] *= size[:, up]
    return rotation[:, which], position


def _rest_world(nodes: Nodes) -> np.ndarray:
    return local_to_model(nodes, rest_pose(nodes, 1))[0]


def same_rig(source: Nodes, target: Nodes, tolerance_degrees: float = REST_TOLERANCE_DEGREES) -> bool:
    """Whether the joints the two rigs share by name rest in the same world orientations (within
    ``tolerance_degrees``): then name matching plays a clip as it was made. No shared name: False."""
    index = {name: i for i, name in reversed(list(enumerate(target.names)))}
    pairs = [(i, index[name]) for i, name in enumerate(source.names) if name in index]
    if not pairs:
        return False
    mine, theirs = np.array(pairs).T
    a = world_rotations(_rest_world(source)[mine])
    b = world_rotations(_rest_world(target)[theirs])
    # q . q' = cos(angle / 2), either sign (q and -q are one rotation)
    return bool(np.all(np.abs(quat.dot(a, b)) >= np.cos(np.radians(tolerance_degrees) / 2.0)))


def _arc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The shortest rotation taking unit vector ``a`` onto unit vector ``b`` (half-way trick;
    opposite vectors turn half a turn about any axis perpendicular to ``a``)."""
    half = a + b
    norm = np.linalg.norm(half)
    if norm < 1e-12:
        axis = np.cross(a, [1.0, 0.0, 0.0])
        axis = axis if np.linalg.norm(axis) > 1e-6 else np.cross(a, [0.0, 0.0, 1.0])
        return np.append(axis / np.linalg.norm(axis), 0.0)
    half /= norm
    return quat.normalize(np.append(np.cross(a, half), np.dot(a, half)))


def _forward(positions: np.ndarray, roles: Mapping[str, int]) -> np.ndarray:
    """The rig's forward on the ground plane: ``normalize(cross(L - R, up))`` from the upper legs."""
    side = positions[roles["leftUpperLeg"]] - positions[roles["rightUpperLeg"]]
    forward = np.cross(side, _UP)
    forward[1] = 0.0
    norm = np.linalg.norm(forward)
    return forward / norm if norm > 0.0 else np.array([0.0, 0.0, 1.0])


def _about_up(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation about +Y taking ground direction ``a`` to ``b``."""
    angle = np.arctan2(a[2] * b[0] - a[0] * b[2], a[0] * b[0] + a[2] * b[2])
    return np.array([0.0, np.sin(angle / 2.0), 0.0, np.cos(angle / 2.0)])


def _next_role(role: str, roles: tuple[str, ...]) -> str | None:
    chain = next(c for c in CHAINS if role in c)
    return next((r for r in chain[chain.index(role) + 1 :] if r in roles), None)


def _ground_height(positions: np.ndarray, roles: Mapping[str, int]) -> np.ndarray:
    """Lowest height of the foot and toe joints in ``positions`` (..., N, 3): (...)."""
    feet = [roles[r] for r in _FEET if r in roles]
    return positions[..., feet, 1].min(axis=-1)


def retarget_clip(
    clip: Clip,
    source: Nodes,
    target: Nodes,
    source_roles: Mapping[str, int],
    target_roles: Mapping[str, int],
    *,
    index: int,
    name: str,
    up_rest: np.ndarray | None = None,
    up_motion: np.ndarray | None = None,
) -> Clip:
    """``clip`` (on ``source``'s nodes) retargeted onto ``target`` (see the module docstring).

    Parameters
    ----------
    clip : the source rig's clip
    source, target : the two rigs' nodes
    source_roles, target_roles : role -> sorted node index in each rig (:func:`find_roles`), both
        holding at least the hips, the upper legs and a foot; roles mapped in only one are skipped
    index, name : the new clip's index in its table and its name
    up_rest, up_motion : (4,) rotations turning the source's rest pose and motion onto +Y up
        (default: none; glTF is +Y up)

    Returns
    -------
    Clip on ``target``'s nodes, LINEAR, keyed at the source's key times, of the same duration

    Raises
    ------
    ValueError
        A rig whose hips do not rest above its feet (its up is not +Y, or its roles are wrong).
    """
    roles = tuple(r for r in source_roles if r in target_roles)
    up_rest = quat.identity() if up_rest is None else np.asarray(up_rest, dtype=np.float64)
    up_motion = quat.identity() if up_motion is None else np.asarray(up_motion, dtype=np.float64)
    times = np.unique(np.concatenate([c.times for c in clip.channels] or [np.zeros(1)]))
    s = np.array([source_roles[r] for r in roles])
    g = np.array([target_roles[r] for r in roles])

    source_rest, target_rest = _rest_world(source), _rest_world(target)
    p_s0 = quat.rotate(up_rest, source_rest[:, :3, 3])  # (Ns, 3)
    p_g0 = target_rest[:, :3, 3]
    w_s0 = quat.multiply(up_rest, world_rotations(source_rest[s]))  # (R, 4)
    w_g0 = world_rotations(target_rest)  # (Nt, 4): every target node, for the parents below
    turn = _about_up(_forward(p_s0, source_roles), _forward(p_g0, target_roles))  # Y

    # A_r per role, top-down so that a role without a next role can take its chain parent's.
    height_g = p_g0[target_roles["hips"], 1] - _ground_height(p_g0, target_roles)
    height_s = p_s0[source_roles["hips"], 1] - _ground_height(p_s0, source_roles)
    if not (height_g > 0.0 and height_s > 0.0):  # k would flip the body or divide by 0
        which = "the model's" if not height_g > 0.0 else "the clip's rig's"
        raise ValueError(f"{which} hips do not rest above its feet, so its height cannot scale the motion")
    arcs: dict[str, np.ndarray] = {}
    for role in roles:
        following = _next_role(role, roles)
        arc = None
        if following is not None:
            d_g = p_g0[target_roles[following]] - p_g0[target_roles[role]]
            d_s = quat.rotate(turn, p_s0[source_roles[following]] - p_s0[source_roles[role]])
            if min(np.linalg.norm(d_g) / height_g, np.linalg.norm(d_s) / height_s) > _SHORTEST:
                arc = _arc(d_g / np.linalg.norm(d_g), d_s / np.linalg.norm(d_s))
        if arc is None:
            above = chain_parent(role, arcs)
            arc = arcs[above] if above is not None else quat.identity()
        arcs[role] = arc
    a = np.stack([arcs[r] for r in roles])
    # B_r = W_s0^-1 * Y^-1 * A_r * W_g0, constant over time: W_g(t) = Y * W_s(t) * B_r.
    b = quat.multiply(quat.conjugate(w_s0), quat.multiply(quat.conjugate(turn), quat.multiply(a, w_g0[g])))

    rotations_s, positions_s = _posed(source, sample_clip(clip, source, times), s)  # (K, R, 4), (K, Ns, 3)
    w_s = quat.multiply(up_motion, rotations_s)
    w_g = quat.multiply(turn, quat.multiply(w_s, b))

    # World rotations of every target node at each key, level by level: a role's from the
    # formula, any other node's from its parent and its rest local rotation.
    k_count = times.shape[0]
    world = np.broadcast_to(w_g0, (k_count,) + w_g0.shape).copy()
    world[:, g] = w_g
    is_role = np.zeros(target.count, dtype=bool)
    is_role[g] = True
    parent = target.parent
    rest_local = quat.multiply(quat.conjugate(w_g0[np.maximum(parent, 0)]), w_g0)
    bounds = np.searchsorted(target.depth, np.arange(1, int(np.max(target.depth, initial=0)) + 2))
    for start, stop in itertools.pairwise(bounds):
        level = np.arange(start, stop)
        follow = level[~is_role[level]]
        if follow.size:
            world[:, follow] = quat.multiply(world[:, parent[follow]], rest_local[follow])
    parent_world = np.where((parent[g] >= 0)[None, :, None], world[:, np.maximum(parent[g], 0)], quat.identity())
    local = quat.multiply(quat.conjugate(parent_world), w_g)  # (K, R, 4)

    # The hips: height over the ground scaled by k, travel from where the target stands at rest.
    scale = height_g / height_s
    hips_s = quat.rotate(up_motion, positions_s[:, source_roles["hips"]])  # (K, 3)
    feet_s = quat.rotate(up_motion, positions_s[:, [source_roles[r] for r in _FEET if r in source_roles]])
    ground_s = feet_s[..., 1].min()
    hips_g = p_g0[target_roles["hips"]]
    travel = quat.rotate(turn, hips_s - hips_s[0]) * scale
    position = np.empty((k_count, 3))
    position[:, 0], position[:, 2] = hips_g[0] + travel[:, 0], hips_g[2] + travel[:, 2]
    position[:, 1] = _ground_height(p_g0, target_roles) + scale * (hips_s[:, 1] - ground_s)
    hips = target_roles["hips"]
    # The hips' ancestors have no role, so they stand at rest: their world matrix turns the
    # world position into the hips' local translation.
    to_parent = np.linalg.inv(target_rest[parent[hips]]) if parent[hips] >= 0 else np.eye(4)
    translation = position @ to_parent[:3, :3].T + to_parent[:3, 3]

    channels = [Channel(int(node), "rotation", "LINEAR", times, local[:, i]) for i, node in enumerate(g)]
    channels.append(Channel(int(hips), "translation", "LINEAR", times, translation))
    return Clip(index, name, tuple(channels), clip.duration)
