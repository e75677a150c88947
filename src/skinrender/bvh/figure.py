"""A BVH file as a model: a generated figure, a lit capsule per bone, standing on +Y.

Each bone (a node and its parent, End Sites included) gets a capsule from the parent's rest position
to the node's, skinned 100 % to the parent joint (the bone turns with it), so the ordinary GPU
skinning path renders it. The radius is a fraction of the bone's length, kept between a thinnest
and a thickest fraction of the figure's height, so fingers stay visible and a long spine thin.

The figure is stood on +Y by the rotation the motion's up asks for (:mod:`skinrender.bvh.up`: the
signed axis nearest the mean hips-to-head direction over the clip, else at rest), applied to the
roots: their rest TRS and their keys. A rig without a joint named like "head" is shown as the file
has it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from skinrender.asset import Asset, Channel, Clip, Instance, Material, Mesh, Nodes, Primitive, Skin, frozen_array
from skinrender.bvh.up import (
    chain,
    head_joint,
    level_runs,
    motion_direction,
    rest_direction,
    rest_positions,
    up_rotation,
)
from skinrender.limits import Limits, check_limit
from skinrender.maths import quat
from skinrender.maths.transform import trs_to_matrix

__all__ = ["capsules", "figure_asset", "stood_up"]

RADIUS = 0.12  # of the bone's length
THINNEST, THICKEST = 0.004, 0.025  # of the figure's rest height (its largest extent)
SEGMENTS, RINGS = 12, 4  # around a capsule; rings on each half sphere, pole included
MATERIAL = Material(
    name="figure", base_color_factor=(0.72, 0.74, 0.78, 1.0), metallic_factor=0.0, roughness_factor=0.55
)


def figure_asset(asset: Asset, limits: Limits) -> Asset:
    """``asset`` (a BVH file's, from :func:`skinrender.bvh.load_bvh`) stood up, with the figure's
    mesh and skin; its nodes are still the joints, one to one."""
    check_limit(limits, "max_joints", asset.nodes.count, asset.path, "the figure's skin", "joints")
    asset = stood_up(asset, figure_up(asset))
    nodes = asset.nodes
    world = rest_positions(nodes)
    child = np.flatnonzero(nodes.parent >= 0)
    start, end = world[nodes.parent[child]], world[child]
    length = np.linalg.norm(end - start, axis=1)
    height = float(np.ptp(world, axis=0).max(initial=0.0)) or 1.0
    bone = length > 1e-9 * height
    joint, start, end, length = nodes.parent[child][bone], start[bone], end[bone], length[bone]
    radius = np.clip(RADIUS * length, THINNEST * height, THICKEST * height)
    if not joint.size:  # no bone has a length: a ball on each root
        joint = np.flatnonzero(nodes.parent < 0)
        start = end = world[joint]
        radius = np.full(joint.size, 0.5 * height)
    rest_rotation = quat.to_matrix(_world_rotations(nodes))
    bind = np.repeat(np.eye(4)[None], nodes.count, axis=0)
    bind[:, :3, :3] = np.swapaxes(rest_rotation, 1, 2)
    bind[:, :3, 3] = -np.einsum("nij,nj->ni", bind[:, :3, :3], world)
    primitive = capsules(start, end, radius, joint)
    return Asset(
        path=asset.path,
        nodes=nodes,
        meshes=(Mesh("figure", (primitive,), ()),),
        skins=(Skin("figure", frozen_array(np.arange(nodes.count, dtype=np.int32)), frozen_array(bind)),),
        instances=(Instance(node=0, mesh=0, skin=0),),
        materials=(MATERIAL,),
        images=(),
        clips=asset.clips,
        generator=asset.generator,
        warnings=asset.warnings,
    )


def figure_up(asset: Asset) -> np.ndarray:
    """(4,) the rotation standing the figure on +Y: from its motion's up (its rest's without a clip);
    the identity without a head joint."""
    head = head_joint(asset.nodes)
    if head is None:
        return quat.identity()
    hips = chain(asset.nodes, head)[0]
    if asset.clips:
        return up_rotation(motion_direction(asset, asset.clips[0], hips, head))
    return up_rotation(rest_direction(asset.nodes, hips, head))


def stood_up(asset: Asset, turn: np.ndarray) -> Asset:
    """``asset`` with every root's rest TRS and keys turned by the quaternion ``turn``, so the whole
    rig is turned about the origin."""
    if np.allclose(turn, quat.identity()):
        return asset
    nodes = asset.nodes
    roots = nodes.parent < 0
    translation = np.where(roots[:, None], quat.rotate(turn, nodes.translation), nodes.translation)
    rotation = np.where(roots[:, None], quat.multiply(turn, nodes.rotation), nodes.rotation)
    turned = replace(
        nodes,
        translation=frozen_array(translation),
        rotation=frozen_array(rotation),
        matrix=frozen_array(trs_to_matrix(translation, rotation, nodes.scale)),
    )
    clips = tuple(
        Clip(clip.index, clip.name, tuple(_turned(c, turn, roots) for c in clip.channels), clip.duration)
        for clip in asset.clips
    )
    return replace(asset, nodes=turned, clips=clips)


def _turned(channel: Channel, turn: np.ndarray, roots: np.ndarray) -> Channel:
    if not roots[channel.node] or channel.path not in ("translation", "rotation"):
        return channel
    values = quat.rotate(turn, channel.values) if channel.path == "translation" else quat.multiply(turn, channel.values)
    return Channel(channel.node, channel.path, channel.interpolation, channel.times, frozen_array(values))


def _world_rotations(nodes: Nodes) -> np.ndarray:
    """(N, 4) rest world rotations, one step per depth level."""
    world = np.array(nodes.rotation)
    for start, stop in level_runs(nodes):
        world[start:stop] = quat.multiply(world[nodes.parent[start:stop]], nodes.rotation[start:stop])
    return world


def capsules(start: np.ndarray, end: np.ndarray, radius: np.ndarray, joint: np.ndarray) -> Primitive:
    """One primitive of B closed capsules, each rigidly skinned to one joint.

    Parameters
    ----------
    start, end : (B, 3) float64, the axis of each capsule (they may coincide: a ball)
    radius : (B,) float64
    joint : (B,) int, the skin joint each capsule follows

    Returns
    -------
    Primitive, counter-clockwise seen from outside, B x 2 (RINGS + 1) x SEGMENTS vertices
    """
    axis = end - start
    length = np.linalg.norm(axis, axis=1, keepdims=True)
    a = np.divide(axis, length, out=np.tile([0.0, 1.0, 0.0], (len(axis), 1)), where=length > 0)
    hint = np.where(np.abs(a[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    u = np.cross(a, hint)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(a, u)
    # The template: rings from the south pole to the north pole, each half sphere's rings at its end.
    latitude = np.concatenate([np.linspace(-np.pi / 2, 0.0, RINGS + 1), np.linspace(0.0, np.pi / 2, RINGS + 1)])
    north = np.repeat(np.arange(2 * (RINGS + 1)) > RINGS, SEGMENTS)
    lat = np.repeat(latitude, SEGMENTS)
    lon = np.tile(2 * np.pi * np.arange(SEGMENTS) / SEGMENTS, 2 * (RINGS + 1))
    local = np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], axis=1)  # (T, 3) in (u, v, a)
    frame = np.stack([u, v, a], axis=1)  # (B, 3, 3)
    normals = np.einsum("tk,bkj->btj", local, frame)
    positions = start[:, None] + north[None, :, None] * axis[:, None] + radius[:, None, None] * normals
    ring = np.arange(2 * RINGS + 1)[:, None] * SEGMENTS
    j = np.arange(SEGMENTS)[None]
    a0, a1 = ring + j, ring + (j + 1) % SEGMENTS
    b0, b1 = a0 + SEGMENTS, a1 + SEGMENTS
    template = np.concatenate([np.stack([a0, a1, b1], -1), np.stack([a0, b1, b0], -1)]).reshape(-1, 3)
    per = local.shape[0]
    indices = (template[None] + per * np.arange(len(start))[:, None, None]).reshape(-1)
    count = len(start) * per
    joints = np.zeros((count, 4), np.uint16)
    joints[:, 0] = np.repeat(joint, per)
    weights = np.zeros((count, 4), np.float32)
    weights[:, 0] = 1.0
    return Primitive(
        positions=frozen_array(positions.reshape(-1, 3).astype(np.float32)),
        normals=frozen_array(normals.reshape(-1, 3).astype(np.float32)),
        tangents=None,
        texcoords=(),
        colors=None,
        joints=frozen_array(joints),
        weights=frozen_array(weights),
        indices=frozen_array(indices.astype(np.uint32)),
        morph_positions=None,
        morph_normals=None,
        material=0,
    )
