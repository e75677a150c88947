"""The draw list: an Asset turned into what the renderer draws, and posed world matrices turned into
per-frame draw inputs and bounds.

This is the one place that knows both sides: glTF-shaped data (skinrender.asset) and renderer-shaped
data (renderer.scene). It imports no GL.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

import numpy as np

from skinrender.anim.skin import joint_palette
from skinrender.asset import Asset, Material, TextureRef
from skinrender.colour import hex_colour, joint_colours
from skinrender.errors import OptionError
from skinrender.renderer.scene import (
    DIRECTIONAL,
    MAX_PUNCTUAL_LIGHTS,
    POINT,
    SPOT,
    Bones,
    Draw,
    MaterialData,
    MeshData,
    PunctualLights,
    TextureData,
    TextureSlot,
)
from skinrender.terminal import printable


@dataclass(frozen=True)
class DrawItem:
    """Where one drawn primitive takes its matrices from.

    mesh : index of the uploaded MeshData
    instance : index into Asset.instances
    prim : primitive index within the instance's mesh (the P of pose files)
    offset : first matrix of the draw in FrameInputs.matrices
    """

    mesh: int
    instance: int
    prim: int
    offset: int


@dataclass(frozen=True)
class DrawList:
    """meshes : uploaded once; items : one per drawn primitive; skins, rigid_nodes : in the order
    their matrices appear in FrameInputs.matrices (each used skin's palette, then one world matrix
    per rigid instance node)."""

    meshes: tuple[MeshData, ...]
    items: tuple[DrawItem, ...]
    skins: tuple[int, ...]
    rigid_nodes: tuple[int, ...]
    matrix_count: int


def build_draw_list(asset: Asset) -> DrawList:
    """Decide the matrix layout and convert every primitive of every shown instance."""
    materials = _convert_materials(asset)
    used_skins = sorted({i.skin for i in asset.instances if i.skin is not None})
    skin_offset, offset = {}, 0
    for s in used_skins:
        skin_offset[s] = offset
        offset += len(asset.skins[s].joints)

    mesh_index: dict[tuple[int, int, bool], int] = {}
    meshes: list[MeshData] = []
    items: list[DrawItem] = []
    rigid_nodes: list[int] = []
    rigid_offset: dict[int, int] = {}
    for n, inst in enumerate(asset.instances):
        for p, prim in enumerate(asset.meshes[inst.mesh].primitives):
            skinned = inst.skin is not None and prim.joints is not None
            if skinned:
                assert inst.skin is not None  # skinned says so
                matrix_offset = skin_offset[inst.skin]
            else:
                if inst.node not in rigid_offset:
                    rigid_offset[inst.node] = offset + len(rigid_nodes)
                    rigid_nodes.append(inst.node)
                matrix_offset = rigid_offset[inst.node]
            key = (inst.mesh, p, skinned)
            if key not in mesh_index:  # one upload per primitive, however many nodes draw it
                mesh_index[key] = len(meshes)
                meshes.append(_mesh_data(prim, materials, skinned))
            items.append(DrawItem(mesh_index[key], n, p, matrix_offset))
    return DrawList(tuple(meshes), tuple(items), tuple(used_skins), tuple(rigid_nodes), offset + len(rigid_nodes))


def frame_matrices(asset: Asset, draw_list: DrawList, world: np.ndarray) -> np.ndarray:
    """(F, M, 4, 4) float32: every used skin's joint palette, then each rigid node's world matrix."""
    parts = [joint_palette(world, asset.skins[s]) for s in draw_list.skins]
    parts.append(world[:, list(draw_list.rigid_nodes)])
    return np.concatenate(parts, axis=1).astype(np.float32)


def frame_draws(asset: Asset, draw_list: DrawList, weights: np.ndarray) -> list[tuple[Draw, ...]]:
    """The draws of each frame; weights : (F, W) the pose's flat morph-weight vector."""
    nodes = asset.nodes
    per_slot: list[np.ndarray | None] = []
    for item in draw_list.items:
        node = asset.instances[item.instance].node
        if draw_list.meshes[item.mesh].morph_positions is None:
            per_slot.append(None)
        else:
            start = nodes.weight_offset[node]
            per_slot.append(weights[:, start : start + nodes.weight_count[node]].astype(np.float32))
    return [
        tuple(Draw(item.mesh, item.offset, None if w is None else w[f]) for item, w in zip(draw_list.items, per_slot))
        for f in range(weights.shape[0])
    ]


def skin_offsets(asset: Asset, draw_list: DrawList) -> list[int]:
    """The first matrix of each of ``draw_list.skins`` in FrameInputs.matrices."""
    sizes = [len(asset.skins[s].joints) for s in draw_list.skins]
    return [int(o) for o in np.cumsum([0, *sizes[:-1]])] if sizes else []


def joint_nodes(asset: Asset, draw_list: DrawList) -> np.ndarray:
    """(J,) sorted node indices of every joint of the used skins."""
    parts = [asset.skins[s].joints for s in draw_list.skins]
    return np.unique(np.concatenate(parts)).astype(np.int64) if parts else np.zeros(0, np.int64)


def heat_matrices(asset: Asset, draw_list: DrawList, name: str) -> tuple[int, ...]:
    """The matrices of the joint called ``name`` in FrameInputs.matrices: its place in each used
    skin, and its world matrix when rigid meshes hang from it (RenderSettings.heat_joints).

    Raises OptionError (option "joint") listing close names when no used skin has that joint.
    """
    names = asset.nodes.names
    joints = joint_nodes(asset, draw_list)
    matches = [int(n) for n in joints if names[n] == name]
    if not matches:
        known = sorted({names[n] for n in joints})
        if not known:
            raise OptionError(
                f"{asset.path} has no skinned meshes, so no joint weights to show", option="joint", value=name
            )
        close = difflib.get_close_matches(name, known, n=5, cutoff=0.4)
        close += [k for k in known if name.lower() in k.lower() and k not in close][: 5 - len(close)]
        hint = f"did you mean {', '.join(printable(c) for c in close)}? " if close else ""  # names from the file
        raise OptionError(
            f"{asset.path} has no joint of that name; {hint}`skinrender info` lists all {len(known)} joints",
            option="joint",
            value=name,
        )
    node = matches[0]
    found = []
    for skin, offset in zip(draw_list.skins, skin_offsets(asset, draw_list)):
        place = np.flatnonzero(asset.skins[skin].joints == node)
        found += [offset + int(place[0])] if len(place) else []
    found += [
        draw_list.matrix_count - len(draw_list.rigid_nodes) + i
        for i, rigid in enumerate(draw_list.rigid_nodes)
        if rigid == node
    ]
    return tuple(found)


@dataclass(frozen=True)
class Skeleton:
    """What --bones draws, as node indices: joints (J,), and segments (S, 2) of indices into
    ``joints`` (parent, child) wherever a joint's parent node is a joint too; colors (J, 3) the
    marker colour of each joint (its colour in the first used skin that has it)."""

    joints: np.ndarray
    segments: np.ndarray
    colors: np.ndarray


def skeleton(asset: Asset, draw_list: DrawList) -> Skeleton:
    joints = joint_nodes(asset, draw_list)
    place = np.full(asset.nodes.count, -1, dtype=np.int64)
    place[joints] = np.arange(len(joints))
    parents = asset.nodes.parent[joints]
    has_parent = (parents >= 0) & (place[np.maximum(parents, 0)] >= 0)
    segments = np.stack([place[parents[has_parent]], np.flatnonzero(has_parent)], axis=1)
    colors = np.zeros((len(joints), 3), dtype=np.float32)
    coloured = np.zeros(len(joints), dtype=bool)
    for skin in draw_list.skins:
        skin_joints = asset.skins[skin].joints
        rows = place[skin_joints]
        fresh = ~coloured[rows]
        colors[rows[fresh]] = joint_colours(len(skin_joints))[fresh]
        coloured[rows] = True
    return Skeleton(joints, segments.reshape(-1, 2), colors)


def frame_bones(layout: Skeleton, world: np.ndarray) -> list[Bones]:
    """Each frame's Bones from world matrices (F, N, 4, 4)."""
    positions = world[:, layout.joints][..., :3, 3].astype(np.float32)  # (F, J, 3)
    segments = positions[:, layout.segments]  # (F, S, 2, 3)
    return [Bones(segments[f], positions[f], layout.colors) for f in range(len(world))]


LIGHT_KINDS = {"point": POINT, "spot": SPOT, "directional": DIRECTIONAL}


def frame_lights(asset: Asset, world: np.ndarray) -> list[PunctualLights]:
    """Each frame's punctual lights from world matrices (F, N, 4, 4): every light at its node's
    world position, shining along the node's world -Z (KHR_lights_punctual), so lights on
    animated nodes move with them. The first MAX_PUNCTUAL_LIGHTS only (see light_warnings)."""
    lights = asset.lights[:MAX_PUNCTUAL_LIGHTS]
    nodes = np.array([light.node for light in lights], dtype=np.int64)
    placed = world[:, nodes]  # (F, L, 4, 4)
    axis = -placed[..., :3, 2]
    length = np.linalg.norm(axis, axis=-1, keepdims=True)
    # A node scaled to nothing has no direction: it shines down -Z of the world then.
    direction = np.where(length > 1e-12, axis / np.maximum(length, 1e-300), [0.0, 0.0, -1.0]).astype(np.float32)
    position = placed[..., :3, 3].astype(np.float32)
    kind = np.array([LIGHT_KINDS[light.kind] for light in lights], dtype=np.int32)
    color = np.array([[c * light.intensity for c in light.color] for light in lights], np.float32).reshape(-1, 3)
    reach = np.array([light.range or 0.0 for light in lights], dtype=np.float32)
    cone = np.array(
        [
            (np.cos(light.inner_cone), np.cos(light.outer_cone)) if light.kind == "spot" else (1.0, -1.0)
            for light in lights
        ],
        dtype=np.float32,
    ).reshape(-1, 2)
    return [PunctualLights(kind, position[f], direction[f], color, reach, cone) for f in range(len(world))]


def light_warnings(asset: Asset) -> tuple[str, ...]:
    """What a render with the file's lights says about them: lights beyond the shader's arrays."""
    if len(asset.lights) <= MAX_PUNCTUAL_LIGHTS:
        return ()
    return (
        f"the scene places {len(asset.lights)} lights; the first {MAX_PUNCTUAL_LIGHTS} in node order shine, "
        "the others do not",
    )


def joint_legend(asset: Asset, draw_list: DrawList) -> list[dict[str, object]]:
    """The joints view's legend: per used skin, each joint's index, name and '#rrggbb' colour
    as the view shows it (the same table the renderer uploads)."""
    legend: list[dict[str, object]] = []
    for skin in draw_list.skins:
        joints = asset.skins[skin].joints
        for index, (node, colour) in enumerate(zip(joints, joint_colours(len(joints)))):
            legend.append(
                {"skin": int(skin), "joint": index, "name": asset.nodes.names[int(node)], "colour": hex_colour(colour)}
            )
    return legend


@dataclass(frozen=True)
class BoundsModel:
    """Per-matrix boxes that contain every vertex drawn with that matrix, in its own space.

    corners : (M, 8, 3) box corners before the matrix is applied; used : (M,) bool
    """

    corners: np.ndarray
    used: np.ndarray


def build_bounds_model(asset: Asset, draw_list: DrawList, weights: np.ndarray) -> BoundsModel:
    """A skinned vertex is a weighted average of ``M_j @ v`` over its joints' matrices, so it lies
    inside the union of the boxes ``M_j @ box_j``, where box_j bounds the bind-pose vertices that
    joint j influences. Morph targets widen each vertex by the furthest its targets move it at the
    weights ``weights`` (F, W) (the pose's flat morph-weight vectors of the frames framed) reach.
    This frames the model exactly to a box over all frames without skinning any vertex."""
    lo = np.full((draw_list.matrix_count, 3), np.inf)
    hi = np.full((draw_list.matrix_count, 3), -np.inf)
    weights = np.asarray(weights, dtype=np.float64)
    for item in draw_list.items:
        mesh = draw_list.meshes[item.mesh]
        pos = mesh.positions.astype(np.float64)
        node = asset.instances[item.instance].node
        start = asset.nodes.weight_offset[node]
        reach_lo, reach_hi = _morph_reach(mesh, weights[:, start : start + asset.nodes.weight_count[node]])
        if mesh.joints is None:
            idx = np.full(len(pos), item.offset)
        else:
            assert mesh.weights is not None  # joints and weights come together
            vert, k = np.nonzero(mesh.weights > 0)
            idx = item.offset + mesh.joints[vert, k].astype(np.int64)
            pos, reach_lo, reach_hi = pos[vert], reach_lo[vert], reach_hi[vert]
        np.minimum.at(lo, idx, pos + reach_lo)
        np.maximum.at(hi, idx, pos + reach_hi)
    used = np.isfinite(lo).all(axis=1)
    return BoundsModel(box_corners(np.where(used[:, None], lo, 0.0), np.where(used[:, None], hi, 0.0)), used)


def frame_bounds(model: BoundsModel, matrices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World box (lo, hi) of each used matrix's vertices over all frames: (M', 3) each.

    matrices : (F, M, 4, 4) from frame_matrices. Every vertex lies in the convex hull of these
    boxes' corners, which is what the auto camera frames (tighter than one box around all).
    """
    m = matrices[:, model.used].astype(np.float64)
    c = model.corners[model.used]
    world = np.einsum("fmij,mkj->fmki", m[..., :3, :3], c) + m[:, :, None, :3, 3]
    return world.min(axis=(0, 2)), world.max(axis=(0, 2))


def box_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(..., 8, 3) corners of boxes given by (..., 3) lows and highs."""
    pick = np.stack(np.meshgrid([0, 1], [0, 1], [0, 1], indexing="ij"), -1).reshape(8, 3).astype(bool)
    return np.where(pick, hi[..., None, :], lo[..., None, :])


def _morph_reach(mesh: MeshData, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) lowest and highest morph displacement of each vertex, per axis, over weight vectors
    in the box the frames' weights ``weights`` (F, T) span: each target contributes the smaller
    (larger) of its delta at its lowest and its highest weight, since the sum is linear in each."""
    if mesh.morph_positions is None or weights.shape[0] == 0:
        zero = np.zeros((len(mesh.positions), 3))
        return zero, zero
    deltas = mesh.morph_positions.astype(np.float64)  # (T, V, 3)
    count = min(len(deltas), weights.shape[1])
    at_lo = deltas[:count] * weights[:, :count].min(axis=0)[:, None, None]
    at_hi = deltas[:count] * weights[:, :count].max(axis=0)[:, None, None]
    return np.minimum(at_lo, at_hi).sum(axis=0), np.maximum(at_lo, at_hi).sum(axis=0)


def _mesh_data(prim, materials: list[MaterialData], skinned: bool) -> MeshData:
    return MeshData(
        positions=prim.positions,
        indices=prim.indices,
        material=materials[prim.material] if prim.material is not None else MaterialData(),
        normals=prim.normals,
        tangents=prim.tangents,
        texcoords=prim.texcoords,
        colors=prim.colors,
        joints=prim.joints if skinned else None,
        weights=prim.weights if skinned else None,
        morph_positions=prim.morph_positions,
        morph_normals=prim.morph_normals,
    )


def _convert_materials(asset: Asset) -> list[MaterialData]:
    textures: dict[tuple[int, bool, int, int, int | None, int | None], TextureData] = {}

    def slot(ref: TextureRef | None, srgb: bool) -> TextureSlot | None:
        if ref is None:
            return None
        key = (ref.image, srgb, ref.wrap_s, ref.wrap_t, ref.mag_filter, ref.min_filter)
        if key not in textures:  # shared so the renderer uploads each image once
            textures[key] = TextureData(
                asset.images[ref.image].pixels, srgb, ref.wrap_s, ref.wrap_t, ref.mag_filter, ref.min_filter
            )
        return TextureSlot(textures[key], ref.texcoord, uv_transform(ref.offset, ref.rotation, ref.uv_scale))

    def convert(m: Material) -> MaterialData:
        f0 = ((m.ior - 1.0) / (m.ior + 1.0)) ** 2  # KHR_materials_ior: 0.04 at the default 1.5
        return MaterialData(
            base_color=m.base_color_factor,
            base_color_texture=slot(m.base_color_texture, True),
            metallic=m.metallic_factor,
            roughness=m.roughness_factor,
            metallic_roughness_texture=slot(m.metallic_roughness_texture, False),
            normal_texture=slot(m.normal_texture, False),
            normal_scale=m.normal_texture.scale if m.normal_texture else 1.0,
            occlusion_texture=slot(m.occlusion_texture, False),
            occlusion_strength=m.occlusion_texture.scale if m.occlusion_texture else 1.0,
            emissive=_scaled(m.emissive_factor, m.emissive_strength),
            emissive_texture=slot(m.emissive_texture, True),
            dielectric_f0=_scaled(m.specular_color_factor, f0),
            specular_weight=m.specular_factor,
            specular_texture=slot(m.specular_texture, False),
            specular_color_texture=slot(m.specular_color_texture, True),
            alpha_mode=m.alpha_mode,
            alpha_cutoff=m.alpha_cutoff,
            double_sided=m.double_sided,
            unlit=m.unlit,
        )

    return [convert(m) for m in asset.materials]


def _scaled(rgb: tuple[float, float, float], factor: float) -> tuple[float, float, float]:
    r, g, b = rgb
    return (r * factor, g * factor, b * factor)


def uv_transform(
    offset: tuple[float, float], rotation: float, scale: tuple[float, float]
) -> tuple[float, float, float, float, float, float]:
    """KHR_texture_transform's ``T(offset) @ R(rotation) @ S(scale)`` as the 2x3 rows of TextureSlot.

    The extension's rotation matrix is ``[[cos, sin], [-sin, cos]]``: positive angles turn the
    texture counter-clockwise in glTF's top-left texture space.
    """
    c, s = float(np.cos(rotation)), float(np.sin(rotation))
    (sx, sy), (tx, ty) = scale, offset
    return (c * sx, s * sy, float(tx), -s * sx, c * sy, float(ty))
