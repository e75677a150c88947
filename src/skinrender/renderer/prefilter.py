"""Image-based light prefiltered for the split-sum approximation, in numpy (the pure half of ibl.py).

- Diffuse: irradiance as 9 spherical-harmonic coefficients (Ramamoorthi & Hanrahan 2001), stored
  already convolved with the clamped cosine and divided by pi, so the shader's 9-term polynomial
  gives E(n) / pi: the outgoing radiance of a white Lambert surface.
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

from skinrender.renderer.environment import direction_to_uv, equirect_directions, read_environment

BASE_WIDTH = 512  # columns of mip 0 (roughness 0): real viewers downsample the source to about this
SPECULAR_LEVELS = 6  # 512x256 .. 16x8, roughness 0, 0.2, .. 1
SAMPLES = 32  # GGX samples per texel of level 1, doubled at each rougher (and 4x smaller) level
SH_WIDTH = 128  # columns of the map the SH projection integrates (irradiance is very smooth)
LUT_SIZE = 64
LUT_SAMPLES = 512
MIN_ALPHA = 1e-4  # GGX alpha = roughness**2, kept off 0 where the lobe is a delta

EnvironmentKey = tuple[str, ...]


@dataclass(frozen=True)
class PrefilteredEnvironment:
    """specular : mip levels, level k (H / 2**k, W / 2**k, 3) float32 for roughness k / (L - 1)
    sh : (9, 3) float32, coefficients of E(n) / pi on :func:`sh_polynomial`
    """

    specular: tuple[np.ndarray, ...]
    sh: np.ndarray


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
    sh_map = chain[int(np.log2(BASE_WIDTH // SH_WIDTH))]
    return PrefilteredEnvironment(tuple(levels), sh_irradiance_coefficients(sh_map))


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


# Normalisation of each real SH basis function (band 0, 1, 2); sh_polynomial is the rest.
SH_CONSTANTS = np.array([0.282095, 0.488603, 0.488603, 0.488603, 1.092548, 1.092548, 0.315392, 1.092548, 0.546274])


def sh_polynomial(directions: np.ndarray) -> np.ndarray:
    """(..., 9) the polynomials of the SH basis, in ibl.glsl's order: 1, y, z, x, xy, yz, 3z^2 - 1, xz, x^2 - y^2."""
    x, y, z = directions[..., 0], directions[..., 1], directions[..., 2]
    return np.stack(
        [np.ones_like(x), y, z, x, x * y, y * z, 3.0 * z * z - 1.0, x * z, x * x - y * y],
        axis=-1,
    )


def sh_basis(directions: np.ndarray) -> np.ndarray:
    """(..., 9) real spherical harmonics up to band 2 of unit directions (..., 3)."""
    return sh_polynomial(directions) * SH_CONSTANTS


_BAND_OF_COEFFICIENT = np.array([0, 1, 1, 1, 2, 2, 2, 2, 2])
_COSINE_LOBE = np.array([np.pi, 2.0 * np.pi / 3.0, np.pi / 4.0])  # A_l of the clamped cosine


def sh_irradiance_coefficients(radiance: np.ndarray) -> np.ndarray:
    """(9, 3) float32 coefficients of E(n) / pi of an (H, W, 3) equirect radiance map, on
    :func:`sh_polynomial` (the basis constants folded in: the shader evaluates the bare polynomial)."""
    height, width = radiance.shape[:2]
    directions = equirect_directions(height, width)
    edges = np.cos(np.arange(height + 1) / height * np.pi)
    band = (edges[:-1] - edges[1:]) * (2.0 * np.pi / width)  # exact solid angle of a pixel in each row
    solid_angle = np.broadcast_to(band[:, None], (height, width))
    basis = sh_basis(directions) * solid_angle[..., None]  # (H, W, 9)
    coefficients = np.einsum("hwk,hwc->kc", basis, radiance.astype(np.float64))
    scale = _COSINE_LOBE[_BAND_OF_COEFFICIENT] / np.pi * SH_CONSTANTS
    return (coefficients * scale[:, None]).astype(np.float32)


def sh_irradiance(sh: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """E(n) / pi (..., 3) of unit normals (..., 3): the CPU reference of ibl.glsl's diffuse term."""
    return sh_polynomial(np.asarray(normals, dtype=np.float64)) @ np.asarray(sh, dtype=np.float64)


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
