"""Image-based light prefiltered for the split-sum approximation, in numpy (the pure half of ibl.py).

- Diffuse: an irradiance cube map of E(n) / pi, the outgoing radiance of a white Lambert surface,
  integrated from the map itself (:func:`irradiance_cube`), within 1 % of the brute-force sum over
  every pixel even for a small sun (9 spherical harmonics were 2 to 8 % off on such maps).
- Specular: an equirect mip chain, level k prefiltered with the GGX lobe of roughness
  k / (levels - 1) (Karis 2013, N = V = R), by importance sampling with filtered lookups
  (Krivanek & Colbert 2008: each sample reads the source mip whose texels match its solid angle),
  so a few dozen samples per texel give a smooth result.
- The BRDF lookup table: the split sum's second factor, scale and bias of F0 over (n.v,
  roughness), for the height-correlated Smith-GGX visibility the key light uses too.

Prefiltering runs once per environment per process: :func:`prefiltered_environment` is a pure
function of the environment's identity (the studio, or a file's path, size and modification time),
cached with functools.lru_cache; batch workers are processes, so each keeps its own. The built-in
studio's light and the BRDF table never change: they are computed at build time and shipped
(:mod:`skinrender.renderer.studio_light`), so a render only reads them.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass

import numpy as np

from skinrender.renderer.environment import (
    CUBE_FACES,
    cube_directions,
    direction_to_uv,
    equirect_directions,
    read_environment,
)

BASE_WIDTH = 512  # columns of mip 0 (roughness 0): real viewers downsample the source to about this
# 512x256 .. 32x16 for roughness 0, 0.25, .. 1, read at lod = roughness x 4: the Khronos sample
# viewer's five levels and lod mapping (ibl_sampler.js), so a small light blurs between the same two
# lobes at every roughness as there (0.2 steps peaked up to 40 % more or 60 % less at mid roughness).
SPECULAR_LEVELS = 5
SAMPLES = 32  # GGX samples per texel of level 1, doubled at each rougher (and 4x smaller) level
IRRADIANCE_FACE = 32  # texels across a face of the irradiance cube (E is smooth: bilinear is within 0.5 %)
IRRADIANCE_FINE_FACE = 160  # ... when the map has hot pixels: their horizon is a sharp kink in E
IRRADIANCE_CELLS = 64  # columns of the cells whose centroids integrate all but the hot pixels
HOT_RATIO = 16.0  # a pixel this many times the mean luminance power or more is summed on its own
HOT_PIXELS = 256  # at most this many (the brightest): the cost is HOT_PIXELS x 6 x FINE_FACE^2
LUMINANCE = np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)  # Rec. 709: picks hot pixels, places centroids
LUT_SIZE = 64
LUT_SAMPLES = 512
MIN_ALPHA = 1e-4  # GGX alpha = roughness**2, kept off 0 where the lobe is a delta

EnvironmentKey = tuple[str, ...]


@dataclass(frozen=True)
class PrefilteredEnvironment:
    """specular : mip levels, level k (H / 2**k, W / 2**k, 3) float32 for roughness k / (L - 1)
    irradiance : (6, F, F, 3) float32 cube map of E(n) / pi (:func:`irradiance_cube`)
    """

    specular: tuple[np.ndarray, ...]
    irradiance: np.ndarray


def environment_key(environment: str | os.PathLike[str] | None) -> EnvironmentKey:
    """The cache key of an environment: ("studio",) or (real path, size, mtime in ns)."""
    if environment is None:
        return ("studio",)
    path = os.fspath(environment)
    try:
        status = os.stat(path)
    except OSError:
        return ("file", os.path.abspath(path), "missing", "")  # read_environment reports it
    return ("file", os.path.realpath(path), str(status.st_size), str(status.st_mtime_ns))


@functools.lru_cache(maxsize=4)
def prefiltered_environment(key: EnvironmentKey) -> PrefilteredEnvironment:
    """The prefiltered light of the environment ``key`` (from :func:`environment_key`), once per process."""
    if key[0] == "studio":
        from skinrender.renderer.studio_light import studio_prefiltered

        return studio_prefiltered()
    return prefilter(read_environment(key[1]))


def prefilter(radiance: np.ndarray) -> PrefilteredEnvironment:
    """Prefilter an (H, 2H, 3) equirect radiance map (any size; downsampled to BASE_WIDTH first).

    The radiance must be finite and at most ``environment.MAX_RADIANCE``, as :func:`read_environment`
    ensures: the float32 sums of larger values overflow.
    """
    base = downsample_to(np.asarray(radiance, dtype=np.float32), BASE_WIDTH)
    chain = [base]  # float32 throughout: half the memory traffic of the lookups
    while chain[-1].shape[0] > 2:
        chain.append(_halve(chain[-1]))
    levels = [base]
    for level in range(1, SPECULAR_LEVELS):
        height, width = chain[level].shape[:2]
        roughness = level / (SPECULAR_LEVELS - 1)
        directions = equirect_directions(height, width).astype(np.float32)
        levels.append(_ggx_level(chain, directions, roughness, SAMPLES << (level - 1)).astype(np.float32))
    return PrefilteredEnvironment(tuple(levels), irradiance_cube(base))


def chain_level(levels: tuple[np.ndarray, ...], roughness: float) -> tuple[int, float]:
    """The mip level the shader reads for ``roughness`` (``roughness * (L - 1)``): the sharper of
    the two levels it blends, and how far towards the next one."""
    lod = float(np.clip(roughness, 0.0, 1.0)) * (len(levels) - 1)
    low = min(int(np.floor(lod)), len(levels) - 1)
    return low, lod - low


def specular_at(levels: tuple[np.ndarray, ...], roughness: float, directions: np.ndarray) -> np.ndarray:
    """(..., 3) float32 prefiltered radiance along unit ``directions`` for one ``roughness``: the
    mip chain's trilinear lookup (:func:`chain_level`), the numpy twin of the shader's textureLod
    on the chain."""
    low, fraction = chain_level(levels, roughness)
    radiance = sample_equirect(levels[low], directions)
    if fraction > 0.0:
        radiance = radiance * (1.0 - fraction) + sample_equirect(levels[low + 1], directions) * fraction
    return radiance.astype(np.float32)


def downsample_to(image: np.ndarray, width: int) -> np.ndarray:
    """An (H, 2H, C) equirect map as (width / 2, width, C): box-filtered by the whole factor when
    it is a multiple of ``width`` wide (1k, 2k, 4k maps), bilinearly resampled to one first otherwise."""
    height, columns = image.shape[:2]
    factor = max(1, round(columns / width))
    if (height, columns) != (width * factor // 2, width * factor):
        image = _resample(image, width * factor // 2, width * factor)
    if factor > 1:
        image = image.reshape(width // 2, factor, width, factor, -1).mean(axis=(1, 3))
    return image.astype(np.float32, copy=False)


def _resample(image: np.ndarray, height: int, width: int) -> np.ndarray:
    """Bilinear resample of an equirect map to (height, width) at pixel centres."""
    return sample_equirect(image, equirect_directions(height, width))


def _halve(image: np.ndarray) -> np.ndarray:
    h, w = image.shape[:2]
    return image.reshape(h // 2, 2, w // 2, 2, -1).mean(axis=(1, 3))


def sample_equirect(image: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Bilinear lookup of an (H, W, C) equirect map along unit directions (..., 3): u wraps, v clamps."""
    u, v = direction_to_uv(directions)
    return _bilinear(image, u, v)


def _bilinear(image: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Bilinear lookup of an (H, W, C) equirect map at texture coordinates (u wraps, v clamps)."""
    height, width = image.shape[:2]
    x = u * width - 0.5
    y = np.clip(v * height - 0.5, 0.0, height - 1.0)
    x0 = np.floor(x)
    y0 = np.minimum(np.floor(y), max(height - 2, 0))
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    column = x0.astype(np.int64) % width
    row = y0.astype(np.int64) * width
    below = np.minimum(row + width, (height - 1) * width)
    right = np.where(column + 1 == width, 0, column + 1)
    flat = image.reshape(height * width, -1)
    top = flat.take(row + column, axis=0) * (1.0 - fx) + flat.take(row + right, axis=0) * fx
    bottom = flat.take(below + column, axis=0) * (1.0 - fx) + flat.take(below + right, axis=0) * fx
    return top * (1.0 - fy) + bottom * fy


def hammersley(count: int) -> np.ndarray:
    """(count, 2) float64 low-discrepancy points in [0, 1)^2 (i / n, radical inverse of i)."""
    i = np.arange(count, dtype=np.uint32)
    bits: np.ndarray = i.copy()
    bits = ((bits << 16) | (bits >> 16)) & 0xFFFFFFFF
    bits = ((bits & 0x55555555) << 1) | ((bits & 0xAAAAAAAA) >> 1)
    bits = ((bits & 0x33333333) << 2) | ((bits & 0xCCCCCCCC) >> 2)
    bits = ((bits & 0x0F0F0F0F) << 4) | ((bits & 0xF0F0F0F0) >> 4)
    bits = ((bits & 0x00FF00FF) << 8) | ((bits & 0xFF00FF00) >> 8)
    return np.stack([i / count, bits.astype(np.float64) / 2.0**32], axis=-1)


def ggx_half_vectors(count: int, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """GGX-distributed half vectors about +z (tangent space) and each one's D(h) (n.h weighted pdf / (n.h))."""
    xi = hammersley(count)
    a2 = alpha * alpha
    cos_theta = np.sqrt((1.0 - xi[:, 0]) / (1.0 + (a2 - 1.0) * xi[:, 0]))
    sin_theta = np.sqrt(1.0 - cos_theta**2)
    phi = 2.0 * np.pi * xi[:, 1]
    h = np.stack([sin_theta * np.cos(phi), sin_theta * np.sin(phi), cos_theta], axis=-1)
    d = a2 / (np.pi * ((a2 - 1.0) * cos_theta**2 + 1.0) ** 2)
    return h, d


def _tangent_frames(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangent and bitangent perpendicular to each unit normal of (..., 3)."""
    helper = np.where(np.abs(n[..., 1:2]) < 0.999, np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0]))
    t = np.cross(helper, n)
    t /= np.linalg.norm(t, axis=-1, keepdims=True)
    return t, np.cross(n, t)


def _ggx_level(chain: list[np.ndarray], n: np.ndarray, roughness: float, samples: int) -> np.ndarray:
    """Radiance of the GGX lobe of ``roughness`` around each direction of ``n`` (N = V = R).

    Every texel uses the same sample pattern in its own tangent frame; too few samples for a wide
    lobe would pull its centre off along that pattern, hence more samples on rougher levels.
    """
    alpha = max(roughness * roughness, MIN_ALPHA)
    half_vectors, d = ggx_half_vectors(samples, alpha)
    t, b = _tangent_frames(n)
    base_height, base_width = chain[0].shape[:2]
    texel_solid_angle = 4.0 * np.pi / (base_height * base_width)
    total = np.zeros(n.shape[:-1] + (3,), dtype=np.float32)
    weight = 0.0
    for h_tangent, density in zip(half_vectors, d):  # a loop over samples: each step covers every texel
        h = t * np.float32(h_tangent[0]) + b * np.float32(h_tangent[1]) + n * np.float32(h_tangent[2])
        n_dot_h = np.float32(h_tangent[2])
        l_dir = 2.0 * n_dot_h * h - n
        n_dot_l = 2.0 * n_dot_h * n_dot_h - 1.0  # the same for every texel, since N = V
        if n_dot_l <= 0.0:
            continue
        pdf = density / 4.0  # D(h) n.h / (4 v.h) with v.h = n.h
        sample_solid_angle = 1.0 / (samples * pdf)
        lod = float(np.clip(0.5 * np.log2(sample_solid_angle / texel_solid_angle) + 1.0, 0.0, len(chain) - 1))
        low = int(np.floor(lod))
        high = min(low + 1, len(chain) - 1)
        fraction = lod - low
        u, v = direction_to_uv(l_dir)
        value = _bilinear(chain[low], u, v)
        if fraction > 0.0:
            value = value * (1.0 - fraction) + _bilinear(chain[high], u, v) * fraction
        total += value * np.float32(n_dot_l)
        weight += float(n_dot_l)
    return total / np.float32(max(weight, 1e-12))


def sample_cube(cube: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Bilinear lookup of a (6, F, F, C) cube map along unit ``directions`` (..., 3), seamless as
    GL_TEXTURE_CUBE_MAP_SEAMLESS filters: a neighbour past a face's edge is the texel of the face
    beside it at the same place along the edge. The numpy twin of the shaders' lookup."""
    indices, weights = _cube_taps(cube.shape[1], np.asarray(directions, dtype=np.float64))
    flat = cube.reshape(-1, cube.shape[-1])
    return sum(flat.take(indices[..., k], axis=0) * weights[..., k, None] for k in range(4))


def _cube_taps(size: int, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(..., 4) flat texel indices into a (6, size, size) cube and their bilinear weights."""
    face, s, t = _cube_coordinates(directions)
    x, y = s * size - 0.5, t * size - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = x - x0, y - y0
    indices, weights = [], []
    for dy, dx in ((0, 0), (0, 1), (1, 0), (1, 1)):  # the four taps
        column, row = x0 + dx, y0 + dy
        inside = (column >= 0) & (column < size) & (row >= 0) & (row < size)
        # Just past the edge, at the same place along it: GL reads the texel of the other face that
        # shares the edge at that place (and, at a corner, one of the three there).
        edge = 1.0 + 0.5 / size
        sc = np.clip((column + 0.5) / size * 2.0 - 1.0, -edge, edge)
        tc = np.clip((row + 0.5) / size * 2.0 - 1.0, -edge, edge)
        extended = np.zeros(directions.shape)
        for k, axes in enumerate(CUBE_FACES):  # a loop over the six faces
            on = face == k
            extended[on] = np.stack(axes(sc[on], tc[on]), axis=-1)
        other, s2, t2 = _cube_coordinates(extended)
        f = np.where(inside, face, other)
        i = np.where(inside, column, np.clip(np.floor(s2 * size), 0, size - 1)).astype(np.int64)
        j = np.where(inside, row, np.clip(np.floor(t2 * size), 0, size - 1)).astype(np.int64)
        indices.append((f * size + j) * size + i)
        weights.append((fx if dx else 1.0 - fx) * (fy if dy else 1.0 - fy))
    return np.stack(indices, axis=-1), np.stack(weights, axis=-1)


@functools.lru_cache(maxsize=1)
def _upsampling(coarse: int, fine: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The fine cube's texel directions and the taps of the coarse cube a lookup reads there."""
    directions = cube_directions(fine)
    indices, weights = _cube_taps(coarse, directions)
    return directions.astype(np.float32), indices, weights.astype(np.float32)


@functools.lru_cache(maxsize=1)
def _directions(height: int, width: int, cube: int) -> tuple[np.ndarray, np.ndarray]:
    """float32 pixel directions of an equirect map and texel directions of a cube, made once."""
    return equirect_directions(height, width).astype(np.float32), cube_directions(cube).astype(np.float32)


def _cube_coordinates(d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The face (GL layer order) of each direction (..., 3) and its face coordinates s, t in [0, 1]
    (the GL spec's table of major axes, the inverse of environment.cube_directions)."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    major = np.argmax(np.abs(d), axis=-1)
    face = 2 * major + np.where(np.take_along_axis(d, major[..., None], axis=-1)[..., 0] < 0, 1, 0)
    sc = np.select([face == 0, face == 1, face < 4, face == 4], [-z, z, x, x], -x)
    tc = np.select([face == 2, face == 3], [z, -z], -y)
    ma = np.max(np.abs(d), axis=-1)
    return face, 0.5 * (sc / ma + 1.0), 0.5 * (tc / ma + 1.0)


def irradiance_cube(base: np.ndarray) -> np.ndarray:
    """(6, F, F, 3) float32 cube map of E(n) / pi (the outgoing radiance of a white Lambert
    surface) of the (H, 2H, 3) equirect radiance ``base`` (the prefilter's mip 0).

    E(n) = sum over the map of L(w) max(0, n.w) dOmega, as one matrix product of clamped cosines
    against cells of the map (IRRADIANCE_CELLS wide), each its power at its luminance centroid (so
    a light inside a cell keeps its direction), with each normal's weights normalised so a uniform
    map gives exactly pi L. The brightest pixels (a sun, a window: HOT_RATIO times the mean and more,
    HOT_PIXELS at most) are summed one by one instead, at full resolution and on a finer cube
    (IRRADIANCE_FINE_FACE): the cosine's kink at their horizon is too sharp for cells or for
    IRRADIANCE_FACE texels to interpolate. Without such pixels the cube is IRRADIANCE_FACE wide.
    """
    base = np.asarray(base, dtype=np.float32)
    height, width = base.shape[:2]
    solid_angle = _row_solid_angles(height, width)[:, None, None]
    power = base * solid_angle  # (H, W, 3) L dOmega
    luminance = power @ LUMINANCE
    hot = _hot_pixels(luminance)
    cold = power.copy()
    cold.reshape(-1, 3)[hot] = 0.0
    directions, coarse = _directions(height, width, IRRADIANCE_FACE)
    cell_power, cell_directions = _cells(cold, directions, IRRADIANCE_CELLS)
    cube = _clamped_cosine(coarse, cell_directions) @ cell_power * _normalisation(height, width)[..., None]
    if len(hot):
        fine, indices, weights = _upsampling(IRRADIANCE_FACE, IRRADIANCE_FINE_FACE)
        flat = cube.reshape(-1, 3)
        upsampled = sum(flat.take(indices[..., k], axis=0) * weights[..., k, None] for k in range(4))
        hot_directions, hot_power = directions.reshape(-1, 3)[hot], power.reshape(-1, 3)[hot]
        # A loop over the six faces: the cosines of one face at a time (26 MB, not 157, at most).
        cube = upsampled + np.stack([_clamped_cosine(face, hot_directions) @ hot_power for face in fine])
    return (cube / np.pi).astype(np.float32)


def _row_solid_angles(height: int, width: int) -> np.ndarray:
    """(H,) float32 exact solid angle of one pixel of each row of an equirect map."""
    edges = np.cos(np.arange(height + 1) / height * np.pi)
    return ((edges[:-1] - edges[1:]) * (2.0 * np.pi / width)).astype(np.float32)


def _hot_pixels(luminance: np.ndarray) -> np.ndarray:
    """Flat indices of the brightest pixels of (H, W) luminance power: HOT_RATIO times the mean
    and more, the HOT_PIXELS brightest at most."""
    flat = luminance.reshape(-1)
    threshold = HOT_RATIO * float(flat.mean())
    count = min(int(np.count_nonzero(flat > threshold)), HOT_PIXELS)
    if count == 0 or threshold <= 0.0:
        return np.zeros(0, dtype=np.int64)
    return np.argpartition(flat, len(flat) - count)[len(flat) - count :]


def _cells(power: np.ndarray, directions: np.ndarray, width: int) -> tuple[np.ndarray, np.ndarray]:
    """(P, 3) power and (P, 3) unit luminance centroid of the (width / 2, width) cells of an
    (H, W, 3) map of L dOmega with its pixel ``directions``; an unlit cell keeps its geometric centroid."""
    height, columns = power.shape[:2]
    fy, fx = height // (width // 2), columns // width

    def cell_sum(values: np.ndarray) -> np.ndarray:
        return values.reshape(width // 2, fy, width, fx, -1).sum(axis=(1, 3)).reshape(width * width // 2, -1)

    luminance = (power @ LUMINANCE).astype(np.float64)
    weights = np.where(luminance > 0.0, luminance, _row_solid_angles(height, columns)[:, None] * 1e-30)
    centroid = cell_sum(directions * weights[..., None])  # float64: the unlit cells' tiny weights
    centroid /= np.linalg.norm(centroid, axis=-1, keepdims=True)
    return cell_sum(power), centroid.astype(np.float32)


def _clamped_cosine(normals: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """(..., P) max(0, n.w) of unit ``normals`` (..., 3) and (P, 3) ``directions``, in float32."""
    cosines = normals @ directions.T
    return np.maximum(cosines, 0.0, out=cosines)


@functools.lru_cache(maxsize=2)
def _normalisation(height: int, width: int) -> np.ndarray:
    """(6, F, F) pi over what the cells give a uniform map of radiance 1 at each texel: the factor
    that makes the cell quadrature integrate the clamped cosine exactly."""
    uniform = np.broadcast_to(_row_solid_angles(height, width)[:, None, None], (height, width, 3))
    directions, coarse = _directions(height, width, IRRADIANCE_FACE)
    cell_power, cell_directions = _cells(uniform, directions, IRRADIANCE_CELLS)
    factor = np.pi / (_clamped_cosine(coarse, cell_directions) @ cell_power[:, 0])
    factor.flags.writeable = False
    return factor


def smith_ggx_visibility(
    n_dot_v: np.ndarray | float, n_dot_l: np.ndarray | float, alpha: np.ndarray | float
) -> np.ndarray:
    """Height-correlated Smith-GGX V = G / (4 n.l n.v), exact form (Heitz 2014)."""
    a2 = alpha * alpha
    gv = n_dot_l * np.sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2)
    gl = n_dot_v * np.sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2)
    return 0.5 / np.maximum(gv + gl, 1e-12)


def brdf_row(lut: np.ndarray, roughness: float) -> np.ndarray:
    """(columns, 2) float32: the row of :func:`brdf_lut` at one roughness, interpolated between
    the rows beside it as a bilinear lookup would (clamped at the first and last row centre)."""
    y = float(np.clip(np.clip(roughness, 0.0, 1.0) * len(lut) - 0.5, 0.0, len(lut) - 1))
    low = min(int(y), len(lut) - 2)
    return (lut[low] * (1.0 - (y - low)) + lut[low + 1] * (y - low)).astype(np.float32)


def split_sum_brdf(n_dot_v: np.ndarray, roughness: float, samples: int = LUT_SAMPLES) -> np.ndarray:
    """(V, 2) float64 scale and bias of F0 for one roughness and (V,) values of n.v (Karis 2013):
    the directional albedo of the GGX specular lobe is F0 * scale + bias."""
    n_dot_v = np.asarray(n_dot_v, dtype=np.float64)
    alpha = max(roughness * roughness, MIN_ALPHA)
    h, _ = ggx_half_vectors(samples, alpha)  # (S, 3) about n = +z
    v = np.stack([np.sqrt(1.0 - n_dot_v**2), np.zeros_like(n_dot_v), n_dot_v], axis=-1)  # (V, 3)
    v_dot_h = v @ h.T  # (V, S)
    n_dot_h = h[None, :, 2]
    n_dot_l = 2.0 * v_dot_h * n_dot_h - n_dot_v[:, None]  # l = 2 (v.h) h - v, its z
    valid = (n_dot_l > 0.0) & (v_dot_h > 0.0)
    nl = np.where(valid, n_dot_l, 0.0)
    # pdf(l) = D n.h / (4 v.h), so f n.l / pdf = F V 4 n.l v.h / n.h: D cancels.
    g = np.where(valid, smith_ggx_visibility(n_dot_v[:, None], nl, alpha) * 4.0 * nl * v_dot_h / n_dot_h, 0.0)
    fresnel = (1.0 - np.clip(v_dot_h, 0.0, 1.0)) ** 5
    return np.stack([((1.0 - fresnel) * g).mean(axis=1), (fresnel * g).mean(axis=1)], axis=-1)


def brdf_lut() -> np.ndarray:
    """The (LUT_SIZE, LUT_SIZE, 2) table of :func:`compute_brdf_lut`, as shipped (read once per process)."""
    from skinrender.renderer.studio_light import packaged

    return packaged()["brdf_lut"]


def compute_brdf_lut(size: int = LUT_SIZE, samples: int = LUT_SAMPLES) -> np.ndarray:
    """(size, size, 2) float32: [roughness row, n.v column] -> (scale, bias) of F0 in the split sum.

    Texel (j, i) is at n.v = (i + 0.5) / size and roughness = (j + 0.5) / size, so a bilinear
    lookup at (n.v, roughness) reads the table at exactly those values. The environment's single-
    scattering reflectance is F0 * scale + bias; the shader's ``environment_fresnel`` (ibl.glsl)
    adds the roughness-dependent Fresnel and the multiple scattering (Fdez-Aguera 2019) from it.
    """
    centres = (np.arange(size) + 0.5) / size
    # A loop over rows (roughness): each covers every n.v and every sample at once.
    return np.stack([split_sum_brdf(centres, float(r), samples) for r in centres]).astype(np.float32)
