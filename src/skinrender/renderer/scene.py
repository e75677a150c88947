"""What the renderer is given: plain arrays, nothing from glTF or the animation system.

Meshes, materials and textures are uploaded once; each frame brings a FrameInputs with one flat
array of matrices for the whole scene and a list of draws that point into it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from skinrender.renderer.film import FilmLook
from skinrender.renderer.lighting import Lighting

CLAMP_TO_EDGE, MIRRORED_REPEAT, REPEAT = 33071, 33648, 10497  # GL wrap modes, as in glTF samplers
UV_IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0)
MAX_PUNCTUAL_LIGHTS = 16  # the lit shader's uniform arrays; lights beyond these do not shine


@dataclass(frozen=True)
class RenderSettings:
    """How a Renderer draws: everything fixed for the frames of one render.

    width, height : image size in pixels
    msaa : samples per pixel, 0 (off), 2, 4 or 8 (as far as the driver allows)
    shade : "lit", "unlit", "normals", "weights", "joints" or "mask"
    background : linear straight-alpha RGBA; "mask" always uses transparent black
    output : "srgb8" (uint8, straight alpha) or "linear" (float32, premultiplied)
    depth : also return the view-axis distance of each pixel
    ground : "floor" draws a floor with a soft shadow of the meshes at FrameInputs.ground,
        "shadow" only the shadow, as black with alpha (a shadow catcher), None nothing (lit and
        unlit only; frames without FrameInputs.ground get no ground)
    heat_joints : "weights" only: show the weight of one joint as a heat map; its matrices in
        FrameInputs.matrices (one per skin that has the joint, or the rigid node's), None: the
        joint colours blended by weight
    bones : draw FrameInputs.bones over the image
    lighting : which lights shine in the "lit" view (the environment, the key light, the
        FrameInputs.lights), and the environment (default: the built-in studio, with the key light)
    anisotropy : the most samples anisotropic filtering takes in trilinear textures; 1 turns it
        off; None: the driver's most up to 16 on a GPU, off on a software rasteriser (llvmpipe,
        where it costs up to 2.4x per textured frame)
    film : exposure and tone curve of the "lit" view; its default curve depends on ``output``
        (neutral for srgb8, none for linear)
    """

    width: int
    height: int
    msaa: int = 0
    shade: str = "lit"
    background: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    output: str = "srgb8"
    depth: bool = False
    ground: str | None = None
    heat_joints: tuple[int, ...] | None = None
    bones: bool = False
    lighting: Lighting = field(default_factory=Lighting)
    film: FilmLook = field(default_factory=FilmLook)
    anisotropy: int | None = None


@dataclass(frozen=True)
class TextureData:
    """pixels : (H, W, 4) uint8, row 0 at the top. ``srgb`` is True for colour textures."""

    pixels: np.ndarray
    srgb: bool
    wrap_s: int = REPEAT
    wrap_t: int = REPEAT
    mag_filter: int | None = None  # GL enums, as in glTF samplers; None: LINEAR
    min_filter: int | None = None  # None: LINEAR_MIPMAP_LINEAR


@dataclass(frozen=True)
class TextureSlot:
    """A texture as one material input reads it.

    texcoord : the vertex texture-coordinate set (0 or 1)
    transform : the 2x3 affine ``(a, b, c, d, e, f)`` applied to the coordinates first:
        ``u' = a u + b v + c``, ``v' = d u + e v + f`` (KHR_texture_transform)
    """

    texture: TextureData
    texcoord: int = 0
    transform: tuple[float, float, float, float, float, float] = UV_IDENTITY


@dataclass(frozen=True)
class MaterialData:
    """The metallic-roughness model with the inputs of the glTF core and KHR_materials_* extensions.

    Colours are linear. Texture channels as glTF reads them: metallic = B and roughness = G of
    ``metallic_roughness_texture``; occlusion = R of ``occlusion_texture`` (darkens the ambient
    term only, by ``occlusion_strength``); ``emissive`` (factor x strength) times the sRGB
    ``emissive_texture``; dielectric reflectance at normal incidence
    ``min(dielectric_f0 x specular_color_texture.rgb, 1)`` (``dielectric_f0`` = ((ior - 1) /
    (ior + 1))^2 x specularColorFactor) with weight ``specular_weight`` x ``specular_texture.a``.
    """

    base_color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    base_color_texture: TextureSlot | None = None
    metallic: float = 0.0
    roughness: float = 1.0
    metallic_roughness_texture: TextureSlot | None = None
    normal_texture: TextureSlot | None = None
    normal_scale: float = 1.0
    occlusion_texture: TextureSlot | None = None
    occlusion_strength: float = 1.0
    emissive: tuple[float, float, float] = (0.0, 0.0, 0.0)
    emissive_texture: TextureSlot | None = None
    dielectric_f0: tuple[float, float, float] = (0.04, 0.04, 0.04)
    specular_weight: float = 1.0
    specular_texture: TextureSlot | None = None
    specular_color_texture: TextureSlot | None = None
    alpha_mode: str = "OPAQUE"  # OPAQUE | MASK | BLEND
    alpha_cutoff: float = 0.5
    double_sided: bool = False
    unlit: bool = False

    TEXTURE_SLOTS = (
        "base_color",
        "metallic_roughness",
        "normal",
        "occlusion",
        "emissive",
        "specular",
        "specular_color",
    )

    def textures(self) -> dict[str, TextureSlot]:
        """The slots that hold a texture, by slot name (``<name>_texture`` fields)."""
        slots = {name: getattr(self, f"{name}_texture") for name in self.TEXTURE_SLOTS}
        return {name: slot for name, slot in slots.items() if slot is not None}


@dataclass(frozen=True)
class MeshData:
    """One primitive in canonical form (see skinrender.asset.Primitive for shapes and dtypes).

    ``joints`` index the matrices of the draw starting at Draw.matrix_offset; a mesh without
    joints is rigid and uses the single matrix at Draw.matrix_offset as its model matrix.
    """

    positions: np.ndarray
    indices: np.ndarray
    material: MaterialData
    normals: np.ndarray | None = None
    tangents: np.ndarray | None = None
    texcoords: tuple[np.ndarray, ...] = ()
    colors: np.ndarray | None = None
    joints: np.ndarray | None = None
    weights: np.ndarray | None = None
    morph_positions: np.ndarray | None = None
    morph_normals: np.ndarray | None = None


@dataclass(frozen=True)
class Draw:
    """Draw uploaded mesh ``mesh`` with the matrices from ``matrix_offset`` on.

    morph_weights : (T,) float32 or None, one weight per morph target of the mesh
    """

    mesh: int
    matrix_offset: int
    morph_weights: np.ndarray | None = None


@dataclass(frozen=True)
class Ground:
    """Where a floor goes: under the model's bounds, +y up (glTF).

    height : world y of the floor (the lowest point of the model's bounds)
    center : (3,) world centre of the model's bounds
    radius : radius of a sphere around ``center`` holding the model (the shadow map covers it;
        the floor disc is a few times wider)
    """

    height: float
    center: tuple[float, float, float]
    radius: float

    REACH = 2.4  # the floor disc's radius in model radii; it has faded into the background there

    def rim(self, count: int = 16) -> np.ndarray:
        """(count, 3) points on the floor's outer edge: the camera keeps them before its far plane."""
        angle = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False)
        reach = self.REACH * self.radius
        x, _, z = self.center
        return np.stack([x + reach * np.cos(angle), np.full(count, self.height), z + reach * np.sin(angle)], axis=-1)


@dataclass(frozen=True)
class Bones:
    """The skeleton of one frame, world space: segments (S, 2, 3) float32 from a parent joint to
    its child; joints (J, 3) float32 and their marker colours (J, 3) float32, linear."""

    segments: np.ndarray
    joints: np.ndarray
    colors: np.ndarray


POINT, SPOT, DIRECTIONAL = 0, 1, 2  # PunctualLights.kind


@dataclass(frozen=True)
class PunctualLights:
    """L lights of one frame in world space, as KHR_lights_punctual defines them (Lighting.lights
    "file" makes them shine).

    kind : (L,) int32, POINT, SPOT or DIRECTIONAL
    position : (L, 3) float32 (not read for directional lights)
    direction : (L, 3) float32 unit vectors, the way the light travels (not read for point lights)
    color : (L, 3) float32 linear colour x intensity: candela (point, spot) or lux (directional)
    range : (L,) float32, where the light's reach ends; 0 for none (point and spot lights)
    cone : (L, 2) float32, the cosines of the spot's inner and outer cone angles (1, -1: no cone)
    """

    kind: np.ndarray
    position: np.ndarray
    direction: np.ndarray
    color: np.ndarray
    range: np.ndarray
    cone: np.ndarray

    @property
    def count(self) -> int:
        return len(self.kind)


@dataclass(frozen=True)
class FrameInputs:
    """Everything one frame needs.

    matrices : (M, 4, 4) float32, row-major mathematical layout (translation in [:3, 3]):
        joint matrices (world @ inverseBind) of every skin instance, and world matrices of
        rigid meshes, concatenated
    view, projection : (4, 4) float32, OpenGL conventions, same layout
    draws : the draws, in order
    ground : where a Renderer made with a ``ground`` puts it; None draws no ground
    bones : the skeleton a Renderer made with ``bones=True`` draws; None draws none
    lights : the punctual lights of this frame (lit view, with "file" in RenderSettings.lighting);
        None: none
    """

    matrices: np.ndarray
    view: np.ndarray
    projection: np.ndarray
    draws: tuple[Draw, ...]
    ground: Ground | None = None
    bones: Bones | None = None
    lights: PunctualLights | None = None
