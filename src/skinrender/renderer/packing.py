"""Pure halves of the GL operations: arrays in the layout the shaders read, no GL calls.

Each function here is unit-tested on the CPU; renderer code only hands its results to moderngl.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from skinrender.errors import ResourceLimitError
from skinrender.options import SHADE_MODES
from skinrender.renderer.prefilter import LUT_SIZE
from skinrender.renderer.scene import MIRRORED_REPEAT, Draw, FrameInputs, MeshData

# moderngl attribute formats of what pack_vertex_data returns, by attribute name.
ATTRIBUTE_FORMATS = {
    "a_position": "3f",
    "a_normal": "3f",
    "a_tangent": "4f",
    "a_texcoord0": "2f",
    "a_texcoord1": "2f",
    "a_color0": "4f",
    "a_joints0": "4u2",
    "a_joints1": "4u2",
    "a_weights0": "4f",
    "a_weights1": "4f",
}


def texel_rows(texel_count: int, width: int) -> tuple[int, int]:
    """(width, height) of the smallest texture of at most ``width`` columns holding the texels."""
    width = max(1, min(width, texel_count))
    return width, max(1, -(-texel_count // width))


def palette_to_texture_data(matrices: np.ndarray, width: int) -> np.ndarray:
    """Matrices as RGBA32F texels: matrix m is texels 4m..4m+3 (its columns), rows wrapped.

    Parameters
    ----------
    matrices : (M, 4, 4) float, row-major mathematical layout (translation in [:3, 3])
    width : texture width in texels (the shader wraps texel index i to (i % width, i // width))

    Returns
    -------
    (H, W, 4) float32, zero-padded after the last texel, W <= width
    """
    matrices = np.asarray(matrices, dtype=np.float32)
    if matrices.ndim != 3 or matrices.shape[1:] != (4, 4):
        raise ValueError(f"matrices must be (M, 4, 4), got {matrices.shape}")
    columns = matrices.transpose(0, 2, 1).reshape(-1, 4)  # a mat4 in GLSL is built from columns
    return wrap_texels(columns, width)


def heat_joint(matrices: Sequence[int], matrix_offset: int, matrices_needed: int) -> int:
    """The joint index, within a draw's palette, of the joint whose ``matrices`` (indices into
    FrameInputs.matrices) the weights heat map shows; -1 when the draw's palette has none."""
    for matrix in matrices:
        if matrix_offset <= matrix < matrix_offset + matrices_needed:
            return matrix - matrix_offset
    return -1


def wrap_texels(texels: np.ndarray, width: int) -> np.ndarray:
    """(N, C) texels laid out row by row into an (H, W, C) float32 array, zero-padded: texel i at
    (i % W, i // W), as the shaders' fetches read them."""
    count, channels = texels.shape
    w, h = texel_rows(count, width)
    out = np.zeros((h * w, channels), dtype=np.float32)
    out[:count] = texels
    return out.reshape(h, w, channels)


def morph_to_texture_data(mesh: MeshData, width: int) -> np.ndarray | None:
    """Morph target deltas as RGBA32F texels, or None for a mesh without targets.

    Texel ``(t * V + v) * S`` is the position delta of vertex v in target t and, when the mesh has
    normal deltas (S = 2), the next texel is its normal delta; S = 1 otherwise.

    Returns
    -------
    (H, W, 4) float32, alpha 0, rows wrapped at ``width``
    """
    if mesh.morph_positions is None:
        return None
    parts = [np.asarray(mesh.morph_positions, dtype=np.float32)]
    if mesh.morph_normals is not None:
        parts.append(np.asarray(mesh.morph_normals, dtype=np.float32))
    deltas = np.stack(parts, axis=2)  # (T, V, S, 3)
    texels = np.zeros((*deltas.shape[:3], 4), dtype=np.float32)
    texels[..., :3] = deltas
    return wrap_texels(texels.reshape(-1, 4), width)


def pack_vertex_data(mesh: MeshData) -> dict[str, np.ndarray]:
    """The vertex attributes the shaders read, by attribute name, contiguous and typed.

    Returns
    -------
    dict with ``a_position`` (V, 3) float32 and, where the mesh has them, ``a_normal`` (V, 3),
    ``a_tangent`` (V, 4), ``a_texcoord0/1`` (V, 2), ``a_color0`` (V, 4) float32,
    ``a_joints0/1`` (V, 4) uint16 and ``a_weights0/1`` (V, 4) float32 (the second set only for
    8 influences). Joints and weights with fewer than 4 columns are zero-padded.
    """
    vertex_count = len(mesh.positions)
    arrays: dict[str, np.ndarray | None] = {
        "a_position": mesh.positions,
        "a_normal": mesh.normals,
        "a_tangent": mesh.tangents,
        "a_texcoord0": mesh.texcoords[0] if len(mesh.texcoords) > 0 else None,
        "a_texcoord1": mesh.texcoords[1] if len(mesh.texcoords) > 1 else None,
        "a_color0": mesh.colors,
    }
    packed = {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in arrays.items() if v is not None}
    if mesh.joints is not None:
        influences = joint_influences(mesh)
        assert mesh.weights is not None  # joint_influences refuses joints without weights
        joints = np.zeros((vertex_count, influences), dtype=np.uint16)
        weights = np.zeros((vertex_count, influences), dtype=np.float32)
        joints[:, : mesh.joints.shape[1]] = mesh.joints
        weights[:, : mesh.weights.shape[1]] = mesh.weights
        packed["a_joints0"], packed["a_weights0"] = joints[:, :4].copy(), weights[:, :4].copy()
        if influences == 8:
            packed["a_joints1"], packed["a_weights1"] = joints[:, 4:].copy(), weights[:, 4:].copy()
    for name, array in packed.items():
        if len(array) != vertex_count:
            raise ValueError(f"{name} has {len(array)} rows, positions has {vertex_count}")
    return packed


def joint_influences(mesh: MeshData) -> int:
    """4 or 8: the JOINT_INFLUENCES the mesh needs (0 for a rigid mesh)."""
    if mesh.joints is None:
        return 0
    if mesh.weights is None or mesh.weights.shape != mesh.joints.shape:
        raise ValueError("a skinned mesh needs weights of the same shape as its joints")
    columns = mesh.joints.shape[1]
    if columns > 8:
        raise ResourceLimitError(f"{columns} joint influences per vertex; at most 8 are supported")
    return 4 if columns <= 4 else 8


def mesh_defines(mesh: MeshData, shade: str) -> dict[str, object]:
    """Shader defines for drawing ``mesh`` in shade mode ``shade`` (see the shader files)."""
    if shade not in SHADE_MODES:
        raise ValueError(f"shade must be one of {', '.join(SHADE_MODES)}, got {shade!r}")
    material = mesh.material
    if shade == "lit" and material.unlit:
        shade = "unlit"  # KHR_materials_unlit
    defines: dict[str, object] = {f"SHADE_{shade.upper()}": None}
    flags = {
        "HAS_NORMALS": mesh.normals is not None,
        "HAS_TANGENTS": mesh.tangents is not None,
        "HAS_TEXCOORD_0": len(mesh.texcoords) > 0,
        "HAS_TEXCOORD_1": len(mesh.texcoords) > 1,
        "HAS_COLOR_0": mesh.colors is not None,
        "USE_MORPHING": mesh.morph_positions is not None,
        "HAS_MORPH_NORMALS": mesh.morph_positions is not None and mesh.morph_normals is not None,
        "DOUBLE_SIDED": material.double_sided,
        "ALPHA_MASK": material.alpha_mode == "MASK",
        "ALPHA_BLEND": material.alpha_mode == "BLEND",
    }
    defines.update({name: None for name, on in flags.items() if on})
    influences = joint_influences(mesh)
    if influences:
        defines["USE_SKINNING"] = None
        defines["JOINT_INFLUENCES"] = influences
    for name, slot in material.textures().items():
        # The base colour feeds every view (alpha); the normal map the lit and normals views; the rest lit only.
        read = name == "base_color" or shade == "lit" or (name == "normal" and shade == "normals")
        if read and slot.texcoord in (0, 1) and slot.texcoord < len(mesh.texcoords):
            key = name.upper()
            defines[f"HAS_{key}_TEXTURE"] = None
            defines[f"{key}_TEXCOORD"] = slot.texcoord
            mirror = (slot.texture.wrap_s == MIRRORED_REPEAT, slot.texture.wrap_t == MIRRORED_REPEAT)
            if any(mirror):
                defines[f"{key}_MIRROR"] = f"bvec2({str(mirror[0]).lower()}, {str(mirror[1]).lower()})"
    if shade == "lit" and "HAS_NORMALS" in defines and "HAS_NORMAL_TEXTURE" not in defines:
        defines["VERTEX_IRRADIANCE"] = None  # the shading normal is the vertex normal: irradiance per vertex
    if shade == "lit" and "HAS_METALLIC_ROUGHNESS_TEXTURE" not in defines:
        # The reflection from a cube made for that roughness and the BRDF table's row for it (ibl.py).
        defines["CONSTANT_ROUGHNESS"] = None
        defines["BRDF_COLUMNS"] = LUT_SIZE
    orm = material.occlusion_texture
    if "HAS_OCCLUSION_TEXTURE" in defines and "HAS_METALLIC_ROUGHNESS_TEXTURE" in defines and orm is not None:
        # The usual packing (occlusion R, roughness G, metal B of one image): one fetch for both.
        mr = material.metallic_roughness_texture
        if (
            mr is not None
            and mr.texture is orm.texture
            and (mr.texcoord, mr.transform) == (orm.texcoord, orm.transform)
        ):
            defines["OCCLUSION_IN_METALLIC_ROUGHNESS"] = None
    return defines


def mirrored_draws(matrices: np.ndarray, draws: Sequence[Draw], rigid: Sequence[bool]) -> np.ndarray:
    """(D,) bool: which draws place a rigid mesh with a mirroring model matrix (negative determinant),
    so that their triangles' winding, and with it front and back, is reversed on screen.

    matrices : (M, 4, 4) the frame's matrices; rigid : per uploaded mesh, whether it has no joints
    (a skinned mesh's transform varies per vertex; its winding is taken as given).
    """
    if not draws:
        return np.zeros(0, dtype=bool)
    offsets = np.array([d.matrix_offset for d in draws])
    is_rigid = np.array([rigid[d.mesh] for d in draws], dtype=bool)
    linear = np.asarray(matrices, dtype=np.float64)[offsets, :3, :3]
    return is_rigid & (np.linalg.det(linear) < 0.0)


def premultiplied(color: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """A straight-alpha linear RGBA as the premultiplied value the colour buffer stores."""
    r, g, b, a = (float(c) for c in color)
    return (r * a, g * a, b * a, a)


def morph_weight_layout(draws: Sequence[Draw], target_counts: Sequence[int]) -> tuple[np.ndarray, list[int]]:
    """This frame's morph weights of every draw, concatenated, and each draw's offset into them.

    A draw of a mesh without targets, or with ``morph_weights=None``, takes no space.

    Returns
    -------
    weights : (N,) float32
    offsets : one int per draw
    """
    parts, offsets, total = [], [], 0
    for draw in draws:
        offsets.append(total)
        if draw.morph_weights is not None and target_counts[draw.mesh]:
            weights = np.asarray(draw.morph_weights, dtype=np.float32).reshape(-1)
            parts.append(weights)
            total += len(weights)
    return (np.concatenate(parts) if parts else np.zeros(0, dtype=np.float32)), offsets


def check_frame(
    frame: FrameInputs, draws: Sequence[Draw], matrices_needed: Sequence[int], target_counts: Sequence[int]
) -> None:
    """Raise ValueError, naming the numbers, if ``draws`` cannot be rendered from ``frame``.

    matrices_needed : per uploaded mesh, how many matrices a draw reads from its offset on
    target_counts : per uploaded mesh, its number of morph targets
    """
    matrices = np.asarray(frame.matrices)
    if matrices.ndim != 3 or matrices.shape[1:] != (4, 4):
        raise ValueError(f"FrameInputs.matrices must be (M, 4, 4), got {matrices.shape}")
    for name in ("view", "projection"):
        if np.shape(getattr(frame, name)) != (4, 4):
            raise ValueError(f"FrameInputs.{name} must be (4, 4), got {np.shape(getattr(frame, name))}")
    for i, draw in enumerate(draws):
        if not 0 <= draw.mesh < len(matrices_needed):
            raise ValueError(f"draws[{i}].mesh = {draw.mesh}, but {len(matrices_needed)} meshes are uploaded")
        end = draw.matrix_offset + matrices_needed[draw.mesh]
        if draw.matrix_offset < 0 or end > len(matrices):
            raise ValueError(
                f"draws[{i}] reads matrices {draw.matrix_offset}..{end - 1}, but the frame has {len(matrices)}"
            )
        if draw.morph_weights is not None and target_counts[draw.mesh]:
            count = np.size(draw.morph_weights)
            if count != target_counts[draw.mesh]:
                raise ValueError(
                    f"draws[{i}] has {count} morph weights, mesh {draw.mesh} has {target_counts[draw.mesh]} targets"
                )
