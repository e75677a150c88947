"""The dancer's skeleton: joint names, hierarchy and rest offsets, plus small quaternion helpers.

Every joint has the identity rest rotation, so a joint's local axes in the bind pose are the
world axes (+X the character's left, +Y up, +Z forward). Clips therefore rotate about plain
world-named axes: a negative X rotation swings a leg forwards, a positive Z rotation raises
the left arm. The arms rest in an A-pose, 40 degrees below horizontal.

::

                    head
                     |
                    neck
    hand.R-forearm.R-upper_arm.R-shoulder.R-+-upper_chest-+-shoulder.L-upper_arm.L-forearm.L-hand.L
                                       chest
                                       spine
                              thigh.R-hips-thigh.L
                               shin.R      shin.L
                        toe.R-foot.R      foot.L-toe.L
"""

from __future__ import annotations

import numpy as np

ARM_DROP = np.radians(40.0)
"""Angle of the rest arms below horizontal (A-pose)."""

UPPER_ARM = 0.28
FOREARM = 0.25
THIGH = 0.42
SHIN = 0.42
"""Bone lengths in metres."""

_ARM_DIR = np.array([np.cos(ARM_DROP), -np.sin(ARM_DROP), 0.0])

# (name, parent name, offset from the parent in metres); parents come before children.
_JOINTS: tuple[tuple[str, str | None, tuple[float, float, float]], ...] = (
    ("hips", None, (0.0, 0.94, 0.0)),
    ("spine", "hips", (0.0, 0.09, 0.0)),
    ("chest", "spine", (0.0, 0.13, 0.01)),
    ("upper_chest", "chest", (0.0, 0.13, -0.01)),
    ("neck", "upper_chest", (0.0, 0.17, 0.0)),
    ("head", "neck", (0.0, 0.10, 0.01)),
    *(
        joint
        for side, sign in (("L", 1.0), ("R", -1.0))
        for joint in (
            (f"shoulder.{side}", "upper_chest", (sign * 0.035, 0.125, 0.0)),
            (f"upper_arm.{side}", f"shoulder.{side}", (sign * 0.145, 0.0, -0.01)),
            (f"forearm.{side}", f"upper_arm.{side}", tuple(UPPER_ARM * _ARM_DIR * (sign, 1, 1))),
            (f"hand.{side}", f"forearm.{side}", tuple(FOREARM * _ARM_DIR * (sign, 1, 1))),
            (f"thigh.{side}", "hips", (sign * 0.095, -0.03, 0.0)),
            (f"shin.{side}", f"thigh.{side}", (0.0, -THIGH, 0.0)),
            (f"foot.{side}", f"shin.{side}", (0.0, -SHIN, 0.0)),
            (f"toe.{side}", f"foot.{side}", (0.0, -0.065, 0.125)),
        )
    ),
)

JOINT_NAMES: tuple[str, ...] = tuple(name for name, _, _ in _JOINTS)
"""Joint names, parents before children; also the skin's joint order."""

JOINT = {name: index for index, name in enumerate(JOINT_NAMES)}
"""Joint name -> index into JOINT_NAMES."""

PARENTS = np.array([-1 if p is None else JOINT_NAMES.index(p) for _, p, _ in _JOINTS], np.int32)
"""(J,) int32, parent joint index, -1 for the root (hips)."""

OFFSETS = np.array([offset for _, _, offset in _JOINTS], np.float32)
"""(J, 3) float32, rest translation of each joint relative to its parent (the root's is absolute)."""


def rest_positions() -> np.ndarray:
    """World positions of the joints in the rest pose.

    Returns
    -------
    (J, 3) float64. With identity rest rotations a joint's world position is the sum of the
    offsets along its chain; the loop runs over joints once at build time, not per frame.
    """
    positions = OFFSETS.astype(np.float64)
    for joint, parent in enumerate(PARENTS):
        if parent >= 0:
            positions[joint] += positions[parent]
    return positions


def inverse_bind_matrices() -> np.ndarray:
    """Inverse bind matrices: a translation by minus each joint's rest world position.

    Returns
    -------
    (J, 4, 4) float32, mathematical (row-major) layout; transpose for glTF's column-major storage.
    """
    inverse = np.tile(np.eye(4, dtype=np.float32), (len(JOINT_NAMES), 1, 1))
    inverse[:, :3, 3] = -rest_positions().astype(np.float32)
    return inverse


def quat_axis_angle(axis: np.ndarray | tuple[float, float, float], angle: np.ndarray) -> np.ndarray:
    """Quaternions rotating by ``angle`` about ``axis``.

    Parameters
    ----------
    axis : (3,) or (..., 3) float, need not be unit length
    angle : (...) float64, radians

    Returns
    -------
    (..., 4) float64, (x, y, z, w)
    """
    axis = np.asarray(axis, np.float64)
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    half = 0.5 * np.asarray(angle, np.float64)[..., None]
    return np.concatenate([axis * np.sin(half), np.cos(half)], axis=-1)


def quat_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Shortest-arc quaternions turning directions ``a`` into ``b`` ((..., 3), not antiparallel)."""
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    q = np.concatenate([np.cross(a, b), 1.0 + np.sum(a * b, axis=-1, keepdims=True)], axis=-1)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)
