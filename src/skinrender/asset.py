"""The immutable, validated in-memory form of a glTF file: numpy arrays, no pygltflib objects.

Node arrays are in *sorted* order: by depth, roots first, so every parent comes before its
children and each level of the hierarchy is one contiguous run, evaluated in one step. ``Nodes.gltf_index[i]`` is the glTF index of sorted node ``i`` and
``Nodes.sorted_index[g]`` the reverse. Every other index stored in an Asset (channel targets,
skin joints, instance nodes) is a sorted index. Rotations are quaternions in glTF order (x, y, z, w).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

Path = Literal["translation", "rotation", "scale", "weights"]
Interpolation = Literal["STEP", "LINEAR", "CUBICSPLINE"]
AlphaMode = Literal["OPAQUE", "MASK", "BLEND"]
LightKind = Literal["directional", "point", "spot"]


def frozen_array(a: np.ndarray) -> np.ndarray:
    """Return ``a`` with its write flag cleared, so an Asset cannot be changed by accident."""
    a = np.asarray(a)
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class Nodes:
    """The node hierarchy in parent-before-child order.

    Attributes
    ----------
    names : tuple of str, one per node ("node_<gltf index>" when unnamed)
    parent : (N,) int32, sorted index of the parent, -1 for roots
    depth : (N,) int32, 0 for roots
    gltf_index : (N,) int32, glTF index of each sorted node
    sorted_index : (N,) int32, sorted index of each glTF node
    translation : (N, 3) float64, rest translation
    rotation : (N, 4) float64, rest rotation (x, y, z, w), unit length
    scale : (N, 3) float64, rest scale
    matrix : (N, 4, 4) float64, rest local matrix (T @ R @ S, or the node's `matrix`)
    has_matrix : (N,) bool, the node gave `matrix` rather than TRS; its local transform is
        ``matrix`` unless a clip animates it
    in_scene : (N,) bool, reachable from the roots of the scene that is shown
    weight_offset, weight_count : (N,) int32, each node's slice of the flat morph-weight vector
    rest_weights : (W,) float64, default morph weights (node.weights, else mesh.weights, else 0)
    """

    names: tuple[str, ...]
    parent: np.ndarray
    depth: np.ndarray
    gltf_index: np.ndarray
    sorted_index: np.ndarray
    translation: np.ndarray
    rotation: np.ndarray
    scale: np.ndarray
    matrix: np.ndarray
    has_matrix: np.ndarray
    in_scene: np.ndarray
    weight_offset: np.ndarray
    weight_count: np.ndarray
    rest_weights: np.ndarray

    @property
    def count(self) -> int:
        return len(self.names)


@dataclass(frozen=True)
class Primitive:
    """One drawable primitive, converted to the canonical form the renderer reads.

    positions : (V, 3) float32
    normals : (V, 3) float32 or None
    tangents : (V, 4) float32 or None
    texcoords : tuple of (V, 2) float32, TEXCOORD_0, TEXCOORD_1, ...
    colors : (V, 4) float32 or None, COLOR_0 (RGB files get alpha 1)
    joints : (V, K) uint16 or None, K = 4 or 8 (JOINTS_0 then JOINTS_1), indices into the skin
    weights : (V, K) float32 or None, each row sums to 1
    indices : (I,) uint32, a triangle list (strips and fans are converted at load)
    morph_positions : (T, V, 3) float32 or None, POSITION deltas per morph target
    morph_normals : (T, V, 3) float32 or None
    material : index into Asset.materials, or None for the default material
    """

    positions: np.ndarray
    normals: np.ndarray | None
    tangents: np.ndarray | None
    texcoords: tuple[np.ndarray, ...]
    colors: np.ndarray | None
    joints: np.ndarray | None
    weights: np.ndarray | None
    indices: np.ndarray
    morph_positions: np.ndarray | None
    morph_normals: np.ndarray | None
    material: int | None

    @property
    def vertex_count(self) -> int:
        return int(self.positions.shape[0])

    @property
    def target_count(self) -> int:
        return 0 if self.morph_positions is None else int(self.morph_positions.shape[0])


@dataclass(frozen=True)
class Mesh:
    name: str
    primitives: tuple[Primitive, ...]
    target_names: tuple[str, ...]  # from mesh.extras.targetNames when present


@dataclass(frozen=True)
class Skin:
    """joints : (J,) int32 sorted node indices; inverse_bind : (J, 4, 4) float64 (identity if absent)."""

    name: str
    joints: np.ndarray
    inverse_bind: np.ndarray


@dataclass(frozen=True)
class Instance:
    """A mesh placed in the scene by a node. Skinned instances ignore the node's own transform."""

    node: int  # sorted node index
    mesh: int
    skin: int | None


@dataclass(frozen=True)
class TextureRef:
    """A textureInfo: which image, read through which texture coordinates and sampler.

    ``texcoord`` is the set actually read (KHR_texture_transform's texCoord override applied);
    ``offset``, ``rotation`` (radians) and ``uv_scale`` are KHR_texture_transform's, applied to
    the coordinates as ``T(offset) @ R(rotation) @ S(uv_scale)``.
    """

    image: int  # index into Asset.images
    texcoord: int = 0
    wrap_s: int = 10497  # GL_REPEAT
    wrap_t: int = 10497
    mag_filter: int | None = None
    min_filter: int | None = None
    scale: float = 1.0  # normalTexture.scale / occlusionTexture.strength
    offset: tuple[float, float] = (0.0, 0.0)
    rotation: float = 0.0
    uv_scale: tuple[float, float] = (1.0, 1.0)


@dataclass(frozen=True)
class Material:
    """A glTF material. Texture channels as the spec reads them: metallic = B and roughness = G of
    ``metallic_roughness_texture``, occlusion = R of ``occlusion_texture`` (strength in its
    ``scale``), specular = A of ``specular_texture``, specular colour = RGB (sRGB) of
    ``specular_color_texture``."""

    name: str = "default"
    base_color_factor: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    base_color_texture: TextureRef | None = None
    metallic_factor: float = 1.0
    roughness_factor: float = 1.0
    metallic_roughness_texture: TextureRef | None = None
    normal_texture: TextureRef | None = None
    occlusion_texture: TextureRef | None = None
    emissive_factor: tuple[float, float, float] = (0.0, 0.0, 0.0)
    emissive_texture: TextureRef | None = None
    emissive_strength: float = 1.0  # KHR_materials_emissive_strength
    ior: float = 1.5  # KHR_materials_ior
    specular_factor: float = 1.0  # KHR_materials_specular
    specular_texture: TextureRef | None = None
    specular_color_factor: tuple[float, float, float] = (1.0, 1.0, 1.0)
    specular_color_texture: TextureRef | None = None
    alpha_mode: AlphaMode = "OPAQUE"
    alpha_cutoff: float = 0.5
    double_sided: bool = False
    unlit: bool = False  # KHR_materials_unlit


@dataclass(frozen=True)
class Image:
    """pixels : (H, W, 4) uint8, as stored in the file (sRGB for colour textures), row 0 at the top;
    (0, 0, 4) for an image that textures name but never read, or a KTX2 image loaded only to be
    described (neither is decoded); ``ktx2`` is what a KTX2 image's header says (e.g. ``"KTX2 64x64,
    1 level, ETC1S"``), "" for any other image."""

    name: str
    pixels: np.ndarray
    ktx2: str = ""


@dataclass(frozen=True)
class Channel:
    """One animated property of one node.

    times : (K,) float64, strictly increasing (duplicate keys removed at load, with a warning)
    values : (K, C) float64 for STEP and LINEAR; (K, 3, C) as [in-tangent, value, out-tangent]
        for CUBICSPLINE. C is 3 (translation, scale), 4 (rotation, x y z w) or the node's
        morph-target count (weights).
    """

    node: int
    path: Path
    interpolation: Interpolation
    times: np.ndarray
    values: np.ndarray


@dataclass(frozen=True)
class Clip:
    """An animation. ``duration`` is max_time: the largest key time over all its channels."""

    index: int
    name: str
    channels: tuple[Channel, ...]
    duration: float


@dataclass(frozen=True)
class Light:
    """A KHR_lights_punctual light as a node of the shown scene places it (one per placing node).

    It shines from the node's world position along the node's world -Z (directional and spot).
    ``intensity`` is in lux for directional lights, candela for point and spot lights; ``color``
    is linear. ``range`` None is infinite. Spot cone angles in radians from the axis,
    ``0 <= inner_cone < outer_cone <= pi / 2``.
    """

    name: str
    kind: LightKind
    node: int  # sorted node index
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    range: float | None = None
    inner_cone: float = 0.0
    outer_cone: float = 0.7853981633974483  # pi / 4, the extension's default


@dataclass(frozen=True)
class Asset:
    path: str
    nodes: Nodes
    meshes: tuple[Mesh, ...]
    skins: tuple[Skin, ...]
    instances: tuple[Instance, ...]
    materials: tuple[Material, ...]
    images: tuple[Image, ...]
    clips: tuple[Clip, ...]
    lights: tuple[Light, ...] = ()  # KHR_lights_punctual, in sorted node order
    extensions_used: tuple[str, ...] = ()
    generator: str = ""
    warnings: tuple[str, ...] = field(default=())
