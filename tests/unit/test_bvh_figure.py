"""The figure a BVH model renders as: closed capsules facing out, bound at the rest pose, and the
up rotation that stands a rig on +Y (DESIGN 4c)."""

from __future__ import annotations

import numpy as np
import pytest

from fixtures.bvh_files import ZUP_FIGURE, write_bvh
from skinrender.bvh.figure import capsules
from skinrender.bvh.up import up_rotation
from skinrender.limits import Limits
from skinrender.loading import load_model
from skinrender.maths import quat
from skinrender.posefile import compute_pose
from skinrender.posing import resolve_timeline


def test_capsules_are_round_about_their_axis_and_wound_outwards():
    start = np.array([[0.0, 0, 0], [1, 2, 3], [5, 5, 5]])
    end = np.array([[0.0, 2, 0], [1, 2, -1], [5, 5, 5]])  # the last one a ball
    radius = np.array([0.5, 0.25, 1.0])
    prim = capsules(start, end, radius, np.array([3, 1, 0]))
    per = prim.vertex_count // 3
    p = prim.positions.astype(np.float64).reshape(3, per, 3)
    for b in range(3):  # every vertex lies at its radius from the capsule's segment
        d = end[b] - start[b]
        s = np.clip((p[b] - start[b]) @ d / max(d @ d, 1e-30), 0, 1)
        distance = np.linalg.norm(p[b] - (start[b] + s[:, None] * d), axis=1)
        np.testing.assert_allclose(distance, radius[b], rtol=1e-5)
    np.testing.assert_array_equal(prim.joints[:, 0], np.repeat([3, 1, 0], per))
    assert (prim.weights[:, 0] == 1).all() and (prim.weights[:, 1:] == 0).all()
    tri = prim.indices.reshape(-1, 3)
    a, b, c = (prim.positions[tri[:, k]].astype(np.float64) for k in range(3))
    face = np.cross(b - a, c - a)
    real = np.linalg.norm(face, axis=1) > 1e-9  # pole rings make zero-area triangles
    outward = np.einsum("ij,ij->i", face, prim.normals[tri[:, 0]])
    assert real.sum() > len(tri) / 2 and (outward[real] > 0).all()


@pytest.mark.parametrize("axis", [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)])
def test_up_rotation_turns_the_nearest_signed_axis_onto_y(axis):
    leaning = np.array(axis, float) + 0.3 * np.roll(axis, 1)  # nearest to ``axis``, not on it
    turned = quat.rotate(up_rotation(leaning), np.array(axis, float))
    np.testing.assert_allclose(turned, [0, 1, 0], atol=1e-12)
    keep = np.cross(axis, [0, 1, 0]) if axis[1] == 0 else np.array([1.0, 0, 0])  # shortest: the normal stays
    np.testing.assert_allclose(quat.rotate(up_rotation(leaning), keep), keep, atol=1e-12)


def test_the_figure_is_bound_at_its_rest_pose(tmp_path):
    figure = load_model(str(write_bvh(tmp_path, "zup.bvh", ZUP_FIGURE)), Limits())
    arrays, _ = compute_pose(figure, resolve_timeline(figure, None), 0.0, label="zup", spec=None)
    (key,) = [k for k in arrays if k.startswith("positions/")]
    # frame 0 is the rest pose (the root's position channels hold its OFFSET): skinning leaves the mesh as built
    np.testing.assert_allclose(arrays[key], figure.meshes[0].primitives[0].positions, atol=1e-4)
    lo, hi = arrays[key].min(axis=0), arrays[key].max(axis=0)
    assert hi[1] - lo[1] > 2 * (hi[0] - lo[0])  # upright: 170 tall, 40 wide
