"""A read BVH file -> an ordinary Asset: its joints (and End Sites) as nodes, its motion as one clip.

Conventions (DESIGN 4c): a node's rest translation is its OFFSET and its rest rotation the identity.
Rotations are intrinsic in the listed channel order, angles in degrees: ``Zrotation Xrotation
Yrotation`` is ``R = Rz @ Rx @ Ry`` (column vectors), the quaternion ``qz * qx * qy``. A position
channel replaces that component of the OFFSET (as Blender and MotionBuilder read it), so a file
that lists position channels on every joint, holding the offsets, poses as one that lists none.
Frame i is the key at ``i * Frame Time``; keys are LINEAR (slerp), as glTF samples them.
"""

from __future__ import annotations

import os

import numpy as np

from skinrender.asset import Asset, Channel, Clip, Nodes, frozen_array
from skinrender.bvh.parse import POSITION, ROTATION, Motion, read_bvh
from skinrender.limits import Limits
from skinrender.maths import quat
from skinrender.maths.transform import trs_to_matrix

__all__ = ["euler_quaternions", "load_bvh", "motion_asset"]


def load_bvh(path: str, limits: Limits) -> Asset:
    """Read the BVH file ``path`` into an immutable Asset: the joints as nodes (End Sites as leaf
    nodes named ``<parent>_end``), one LINEAR clip named by the file's stem, no meshes.

    Raises
    ------
    BvhLoadError, InputFileError, ResourceLimitError
        See :func:`skinrender.bvh.parse.read_bvh`.
    """
    return motion_asset(read_bvh(path, limits))


def motion_asset(motion: Motion) -> Asset:
    """The Asset of a read BVH file (see :func:`load_bvh`)."""
    n = len(motion.names)
    order = np.lexsort((np.arange(n), motion.depth)).astype(np.int32)  # by depth, then file order
    sorted_index = np.empty(n, np.int32)
    sorted_index[order] = np.arange(n, dtype=np.int32)
    parent = np.where(motion.parent[order] >= 0, sorted_index[np.maximum(motion.parent[order], 0)], -1)
    translation = np.array(motion.offset[order], dtype=np.float64)
    rotation, scale = quat.identity((n,)), np.ones((n, 3))
    nodes = Nodes(
        names=tuple(motion.names[i] for i in order),
        parent=frozen_array(parent.astype(np.int32)),
        depth=frozen_array(motion.depth[order].astype(np.int32)),
        gltf_index=frozen_array(order),
        sorted_index=frozen_array(sorted_index),
        translation=frozen_array(translation),
        rotation=frozen_array(rotation),
        scale=frozen_array(scale),
        matrix=frozen_array(trs_to_matrix(translation, rotation, scale)),
        has_matrix=frozen_array(np.zeros(n, bool)),
        in_scene=frozen_array(np.ones(n, bool)),
        weight_offset=frozen_array(np.zeros(n, np.int32)),
        weight_count=frozen_array(np.zeros(n, np.int32)),
        rest_weights=frozen_array(np.zeros(0)),
    )
    clips = () if motion.frame_count == 0 else (_clip(motion, sorted_index),)
    return Asset(
        path=motion.path,
        nodes=nodes,
        meshes=(),
        skins=(),
        instances=(),
        materials=(),
        images=(),
        clips=clips,
        generator="BVH",
    )


def _clip(motion: Motion, sorted_index: np.ndarray) -> Clip:
    frames = motion.frames
    times = frozen_array(np.arange(motion.frame_count) * motion.frame_time)  # one array: sampled once
    channels: list[Channel] = []
    rotated, slots = _node_slots(motion, ROTATION)
    if rotated.size:
        column = np.full((rotated.size, 3), -1)
        axis = np.full((rotated.size, 3), -1)
        kind = motion.channel_kind == ROTATION
        column[slots[kind], _slot_in_node(slots[kind])] = np.flatnonzero(kind)
        axis[slots[kind], _slot_in_node(slots[kind])] = motion.channel_axis[kind]
        angles = frames[:, np.maximum(column, 0)]  # (F, R, 3) degrees
        if (column < 0).any():  # a joint with fewer than three rotation channels: 0 for the others
            angles[:, column < 0] = 0.0
        q = euler_quaternions(angles, axis)
        channels += [_channel(sorted_index[node], "rotation", times, q[:, r]) for r, node in enumerate(rotated)]
    moved, slots = _node_slots(motion, POSITION)
    if moved.size:
        kind = motion.channel_kind == POSITION
        values = np.repeat(motion.offset[moved][:, None, :], motion.frame_count, axis=1)  # (P, F, 3)
        values[slots[kind], :, motion.channel_axis[kind]] = frames[:, kind].T
        channels += [_channel(sorted_index[node], "translation", times, values[p]) for p, node in enumerate(moved)]
    channels.sort(key=lambda c: (c.node, c.path))
    duration = float(times[-1]) if channels else 0.0  # max_time: the last key of any channel
    return Clip(0, os.path.splitext(os.path.basename(motion.path))[0], tuple(channels), duration)


def _node_slots(motion: Motion, kind: int) -> tuple[np.ndarray, np.ndarray]:
    """The nodes with channels of ``kind`` (file order), and for every column of the frame table the
    row of its node among them (meaningful where the column is of ``kind``)."""
    nodes = np.unique(motion.channel_node[motion.channel_kind == kind])
    return nodes, np.searchsorted(nodes, motion.channel_node)


def _slot_in_node(rows: np.ndarray) -> np.ndarray:
    """0, 1, 2 for the first, second, third of the (grouped, ascending) ``rows`` of one node."""
    if not rows.size:
        return rows
    starts = np.flatnonzero(np.concatenate([[True], rows[1:] != rows[:-1]]))
    return np.arange(rows.size) - np.repeat(starts, np.diff(np.append(starts, rows.size)))


def _channel(node: int, path: str, times: np.ndarray, values: np.ndarray) -> Channel:
    return Channel(int(node), path, "LINEAR", times, frozen_array(values))  # type: ignore[arg-type]


def euler_quaternions(degrees: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """Intrinsic Euler angles in the listed order -> quaternions (x, y, z, w): ``q1 * q2 * q3``.

    Parameters
    ----------
    degrees : (..., J, 3) float64, the angles of each joint's rotation channels in file order (0
        where a joint lists fewer than three channels)
    axes : (J, 3) int, the axis (0, 1, 2 for X, Y, Z) of each of those channels, -1 where none

    Returns
    -------
    (..., J, 4) float64, unit

    Notes
    -----
    A joint's axes, completed with the ones it does not list (at angle 0), are a permutation
    (a, b, c) of (x, y, z) with parity e (+1 for xyz, yzx, zxy). With ``ci, si`` the cosine and sine
    of half angle i, ``qa(1) qb(2) qc(3)`` is ``w = c1 c2 c3 - e s1 s2 s3``, ``a = s1 c2 c3 + e c1 s2 s3``,
    ``b = c1 s2 c3 - e s1 c2 s3``, ``c = c1 c2 s3 + e s1 s2 c3``: one pass over all joints and frames.
    """
    slot_of = np.where(axes[:, :, None] == np.arange(3), np.arange(3)[:, None], 3 + np.arange(3)).min(axis=1)
    order = np.argsort(slot_of, axis=1)  # (J, 3): the listed axes, then the missing ones
    parity = np.where((order[:, 1] - order[:, 0]) % 3 == 1, 1.0, -1.0)
    # Few, reused buffers: allocating (first touch of) fresh arrays costs more than the arithmetic.
    half = np.multiply(degrees, np.pi / 360.0)
    cos = np.cos(half)
    sin = np.sin(half, out=half)
    (c1, c2, c3), (s1, s2, s3) = np.moveaxis(cos, -1, 0), np.moveaxis(sin, -1, 0)
    shape = degrees.shape[:-1]
    q = np.empty(shape + (4,))
    first, second, part, scratch = (np.empty(shape) for _ in range(4))
    joint = np.arange(axes.shape[0])

    def mix(out: np.ndarray, x: np.ndarray, u: np.ndarray, y: np.ndarray, v: np.ndarray, sign: float) -> None:
        """out = x u + sign e y v."""
        np.multiply(x, u, out=out)
        np.multiply(y, v, out=scratch)
        np.multiply(scratch, sign * parity, out=scratch)
        out += scratch

    np.multiply(c1, c2, out=first)
    np.multiply(s1, s2, out=second)
    mix(q[..., 3], first, c3, second, s3, -1.0)
    mix(part, first, s3, second, c3, 1.0)
    q[..., joint, order[:, 2]] = part
    np.multiply(c1, s2, out=first)
    np.multiply(s1, c2, out=second)
    mix(part, second, c3, first, s3, 1.0)
    q[..., joint, order[:, 0]] = part
    mix(part, first, c3, second, s3, -1.0)
    q[..., joint, order[:, 1]] = part
    return q
