"""Image-based light and the film look on the GPU: reflections, rotation, intensity, exposure,
tone curves against the numpy reference, linear output left untonemapped."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import OpenEXR
import pytest

from skinrender.errors import EnvironmentFileError
from skinrender.golden.compare import Thresholds, compare_images
from skinrender.renderer.environment import equirect_directions
from skinrender.renderer.film import FilmLook, tonemap
from skinrender.renderer.lighting import Lighting
from skinrender.renderer.prefilter import brdf_lut, brdf_row
from skinrender.renderer.renderer import Renderer
from skinrender.renderer.scene import (
    Draw,
    FrameInputs,
    MaterialData,
    MeshData,
    RenderSettings,
    TextureData,
    TextureSlot,
)

pytestmark = pytest.mark.gl

SIZE = 96
DISTANCE = 30.0  # a far camera with a narrow view: nearly parallel rays, so v is about +z everywhere
VIEW = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -DISTANCE], [0, 0, 0, 1]], np.float32)
LINEAR_NONE = FilmLook(tonemap="none")


def perspective(fov_y_degrees: float, near: float = 20.0, far: float = 40.0) -> np.ndarray:
    f = 1.0 / np.tan(np.radians(fov_y_degrees) / 2)
    return np.array(
        [[f, 0, 0, 0], [0, f, 0, 0], [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)], [0, 0, -1, 0]],
        np.float32,
    )


PROJECTION = perspective(2 * np.degrees(np.arctan(2.0 / DISTANCE)))  # the unit sphere spans half the image
RADIUS_PIXELS = SIZE / 4


def sphere(material: MaterialData, rings: int = 48, segments: int = 96) -> MeshData:
    theta, phi = np.meshgrid(np.linspace(0, np.pi, rings), np.linspace(0, 2 * np.pi, segments), indexing="ij")
    normals = np.stack([np.sin(theta) * np.sin(phi), np.cos(theta), np.sin(theta) * np.cos(phi)], -1).reshape(-1, 3)
    grid = np.arange(rings * segments).reshape(rings, segments)
    a, b, c, d = grid[:-1, :-1], grid[:-1, 1:], grid[1:, :-1], grid[1:, 1:]
    indices = np.stack([a, c, b, b, c, d], -1).reshape(-1).astype(np.uint32)
    return MeshData(normals.astype(np.float32), indices, material, normals=normals.astype(np.float32))


MIRROR = sphere(MaterialData(base_color=(1.0, 1.0, 1.0, 1.0), metallic=1.0, roughness=0.0))


def render(gl_ctx, meshes, *, output="linear", view=VIEW, **options) -> np.ndarray:
    black = (0.0, 0.0, 0.0, 1.0)
    settings = RenderSettings(SIZE, SIZE, msaa=0, shade="lit", output=output, background=black, **options)
    with Renderer(gl_ctx, settings) as renderer:
        renderer.upload(meshes)
        draws = tuple(Draw(i, 0) for i in range(len(meshes)))
        return renderer.draw(FrameInputs(np.eye(4, dtype=np.float32)[None], view, PROJECTION, draws)).rgba


@pytest.fixture(scope="module")
def green_patch_environment(tmp_path_factory):
    """Dim grey everywhere but a green disc of 20 degrees radius around +z (towards the camera)."""
    path = tmp_path_factory.mktemp("env") / "patch.exr"
    directions = equirect_directions(128, 256)
    rgb = np.full((128, 256, 3), 0.05, np.float32)
    rgb[directions[..., 2] > np.cos(np.radians(20.0))] = (0.0, 4.0, 0.0)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, {"RGB": rgb}).write(str(path))
    return path


def green_centre(image: np.ndarray) -> tuple[float, float]:
    """(x, y) pixel offset of the green reflection's centroid from the image centre (+y up)."""
    green = image[..., 1] - image[..., 0] > 0.5
    assert green.sum() > 5, "no green reflection found"
    rows, columns = np.nonzero(green)
    return columns.mean() + 0.5 - SIZE / 2, SIZE / 2 - (rows.mean() + 0.5)


def test_a_mirror_sphere_reflects_the_environment_and_rotation_moves_the_reflection(gl_ctx, green_patch_environment):
    def centre(rotation: float) -> tuple[float, float]:
        lighting = Lighting(environment=green_patch_environment, rotation=rotation)
        return green_centre(render(gl_ctx, [MIRROR], lighting=lighting, film=LINEAR_NONE))

    # Unrotated, the patch is behind the camera: the sphere's middle reflects it.
    x, y = centre(0.0)
    assert abs(x) < 1.0 and abs(y) < 1.0
    # Rotated by +90 degrees the patch lies along R_y(90) (0, 0, 1) = +x; a mirror shows +x where
    # its normal halves the angle to the viewer: 45 degrees, sin(45) of the radius to the right.
    x, y = centre(90.0)
    assert x == pytest.approx(np.sin(np.radians(45.0)) * RADIUS_PIXELS, abs=1.5) and abs(y) < 1.0
    x, _ = centre(-90.0)
    assert x == pytest.approx(-np.sin(np.radians(45.0)) * RADIUS_PIXELS, abs=1.5)
    # Turned right round (180 degrees) the patch is behind the sphere: a mirror shows it only at
    # grazing angles, in a thin ring at the silhouette (normals within 10 degrees of side-on).
    image = render(
        gl_ctx, [MIRROR], lighting=Lighting(environment=green_patch_environment, rotation=180.0), film=LINEAR_NONE
    )
    rows, columns = np.nonzero(image[..., 1] - image[..., 0] > 0.5)
    radius = np.hypot(columns + 0.5 - SIZE / 2, SIZE / 2 - (rows + 0.5))
    assert len(radius) > 5 and radius.min() > np.sin(np.radians(70.0)) * RADIUS_PIXELS


def test_the_default_studio_shows_in_smooth_metal(gl_ctx):
    image = render(gl_ctx, [MIRROR], film=LINEAR_NONE)
    inside = np.hypot(*np.mgrid[-SIZE / 2 + 0.5 : SIZE / 2, -SIZE / 2 + 0.5 : SIZE / 2]) < RADIUS_PIXELS - 2
    luminance = image[..., :3].mean(axis=-1)[inside]
    # Soft boxes, walls and floor: a mirror shows contrast, not the flat grey of a uniform ambient.
    assert luminance.max() > 1.0 and np.percentile(luminance, 10) < 0.2


def test_environment_intensity_scales_only_the_environments_light(gl_ctx):
    ball = sphere(MaterialData(base_color=(0.8, 0.5, 0.3, 1.0), roughness=0.6))
    zero, one, two = (
        render(gl_ctx, [ball], lighting=Lighting(intensity=i), film=LINEAR_NONE)[..., :3] for i in (0.0, 1.0, 2.0)
    )
    assert (one - zero).max() > 0.05
    np.testing.assert_allclose(two - one, one - zero, atol=2e-3)  # linear in the intensity


def with_flat_normal_map(mesh: MeshData, tilt: np.ndarray | None = None) -> MeshData:
    """``mesh`` with a normal map of tangent-space +z: the same shading normal, through the fragment
    stage's per-pixel path (a normal map turns VERTEX_IRRADIANCE off)."""
    normals = mesh.normals
    helper = np.where(np.abs(normals[:, 1:2]) < 0.9, [[0.0, 1.0, 0.0]], [[1.0, 0.0, 0.0]])
    tangent = np.cross(helper, normals)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    tangents = np.concatenate([tangent, np.ones((len(normals), 1))], axis=1).astype(np.float32)
    flat = TextureData(np.array([[[128, 128, 255, 255]]], np.uint8), srgb=False)
    material = replace(mesh.material, normal_texture=TextureSlot(flat))
    uv = np.zeros((len(normals), 2), np.float32)
    return replace(mesh, material=material, tangents=tangents, texcoords=(uv,))


def test_irradiance_per_vertex_matches_the_per_pixel_path(gl_ctx):
    # Without a normal map the irradiance cube is read per vertex and interpolated; on the
    # 48 x 96 sphere and on a quad's front and (double-sided) back face it must show what per-pixel gives.
    rough = MaterialData(base_color=(0.9, 0.9, 0.9, 1.0), roughness=1.0, double_sided=True)
    up = np.float32([0.0, 0.6, 0.8])  # towards the camera and up
    corners = np.float32([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]) @ np.float32(
        [[1, 0, 0], [0, 0.8, -0.6], [0, 0.6, 0.8]]
    ) + np.float32([0, 0, 1.5])
    front = MeshData(corners, np.array([0, 1, 2, 0, 2, 3], np.uint32), rough, normals=np.tile(up, (4, 1)))
    # Wound the other way, the camera sees its back face; its normal points away and down, and
    # double-sided shading turns it round to ``up``: E(-n) = even - odd.
    back = replace(front, indices=np.array([0, 2, 1, 0, 3, 2], np.uint32), normals=np.tile(-up, (4, 1)))
    images = {}
    for name, mesh in (("sphere", sphere(rough)), ("front", front), ("back", back)):
        vertex = render(gl_ctx, [mesh], film=LINEAR_NONE)[..., :3]
        pixel = render(gl_ctx, [with_flat_normal_map(mesh)], film=LINEAR_NONE)[..., :3]
        covered = pixel.sum(axis=-1) > 0.01
        assert covered.sum() > 500
        # Within the reference's own error: 8-bit 128 is not tangent-space 0, it tilts the normal by 0.2 deg.
        np.testing.assert_allclose(vertex[covered], pixel[covered], atol=0.01)
        assert np.abs(vertex[covered] - pixel[covered]).mean() < 4e-3
        images[name] = vertex
    np.testing.assert_allclose(images["back"], images["front"], atol=1e-3)
    flipped = replace(front, normals=np.tile(-up, (4, 1)))  # a front face whose normal faces away: darker
    assert (
        render(gl_ctx, [flipped], film=LINEAR_NONE)[SIZE // 2, SIZE // 2, :3].mean()
        < 0.5 * images["front"][SIZE // 2, SIZE // 2].mean()
    )


def with_white_metallic_roughness_map(mesh: MeshData) -> MeshData:
    """The same material read through a metallic-roughness texture of 1s: the mip chain's path."""
    white = TextureData(np.full((1, 1, 4), 255, np.uint8), srgb=False)
    material = replace(mesh.material, metallic_roughness_texture=TextureSlot(white))
    return replace(mesh, material=material, texcoords=(np.zeros((len(mesh.positions), 2), np.float32),))


@pytest.mark.parametrize("metallic", [0.0, 1.0])
@pytest.mark.parametrize("roughness", [0.0, 0.1, 0.35, 0.6, 1.0])
def test_a_constant_roughness_reflects_what_the_mip_chain_gives(gl_ctx, roughness, metallic):
    # A draw of one roughness reads a cube made for it and the BRDF table's row (ibl.py); the same
    # material with a metallic-roughness texture of 1s reads the equirect mip chain and the table
    # texture: the studio's soft boxes and the Fresnel rim must look the same in both.
    ball = sphere(MaterialData(base_color=(0.9, 0.6, 0.3, 1.0), metallic=metallic, roughness=roughness))
    cube = render(gl_ctx, [ball], output="srgb8")
    chain = render(gl_ctx, [with_white_metallic_roughness_map(ball)], output="srgb8")
    assert (cube[..., :3].max(-1) > 16).mean() > 0.15  # the sphere is there and lit
    metrics = compare_images(chain, cube, Thresholds())
    assert metrics.passed, metrics.describe(Thresholds())


def test_exposure_plus_one_ev_doubles_the_linear_light(gl_ctx):
    ball = sphere(MaterialData(base_color=(0.8, 0.5, 0.3, 1.0), roughness=0.6))
    base = render(gl_ctx, [ball], film=FilmLook(exposure=0.0, tonemap="none"))
    brighter = render(gl_ctx, [ball], film=FilmLook(exposure=1.0, tonemap="none"))
    covered = base[..., :3].sum(axis=-1) > 0.01
    assert covered.sum() > 500
    np.testing.assert_allclose(brighter[covered][:, :3], 2.0 * base[covered][:, :3], rtol=2e-3, atol=1e-4)
    np.testing.assert_array_equal(brighter[~covered], base[~covered])  # the background is not scaled


def flat_quads(colours) -> list[MeshData]:
    """One unlit square per colour, side by side across the image's middle (KHR_materials_unlit)."""
    meshes = []
    for i, colour in enumerate(colours):
        x0 = -2.0 + 4.0 * i / len(colours)
        x1 = x0 + 4.0 / len(colours)
        positions = np.array([[x0, -0.5, 0], [x1, -0.5, 0], [x1, 0.5, 0], [x0, 0.5, 0]], np.float32)
        material = MaterialData(base_color=(*colour, 1.0), unlit=True)
        meshes.append(MeshData(positions, np.array([0, 1, 2, 0, 2, 3], np.uint32), material))
    return meshes


COLOURS = [(0.05, 0.05, 0.05), (0.5, 0.3, 0.1), (1.0, 1.0, 1.0), (2.0, 1.0, 0.5), (8.0, 0.2, 3.0)]


def quad_centres(image: np.ndarray) -> np.ndarray:
    columns = ((np.arange(len(COLOURS)) + 0.5) / len(COLOURS) * SIZE).astype(int)
    return image[SIZE // 2, columns, :3].astype(np.float64)


@pytest.mark.parametrize("curve", ["neutral", "aces", "agx", "none"])
def test_gpu_tone_curves_match_the_numpy_reference(gl_ctx, curve):
    image = render(gl_ctx, flat_quads(COLOURS), film=FilmLook(exposure=0.5, tonemap=curve))
    expected = tonemap(np.array(COLOURS), curve, exposure=0.5)
    np.testing.assert_allclose(quad_centres(image), expected, rtol=3e-3, atol=2e-3)  # half-float target


def test_linear_output_is_untonemapped_by_default_and_display_output_is_neutral(gl_ctx):
    linear = render(gl_ctx, flat_quads(COLOURS))
    np.testing.assert_allclose(quad_centres(linear), COLOURS, rtol=2e-3)  # values above 1 kept as they are
    display = render(gl_ctx, flat_quads(COLOURS), output="srgb8")
    encoded = tonemap(np.array(COLOURS), "neutral")
    srgb = np.where(encoded <= 0.0031308, 12.92 * encoded, 1.055 * encoded ** (1 / 2.4) - 0.055) * 255
    np.testing.assert_allclose(quad_centres(display), srgb, atol=1.0)


def test_a_white_albedo_does_not_clip_in_display_output(gl_ctx):
    white = sphere(MaterialData(base_color=(1.0, 1.0, 1.0, 1.0), roughness=0.7))
    lit = render(gl_ctx, [white], output="srgb8")
    covered = lit[..., 0] > 10
    assert covered.sum() > 1000
    assert (lit[covered][:, :3] == 255).mean() < 0.001
    clipped = render(gl_ctx, [white], output="srgb8", film=FilmLook(tonemap="none"))
    assert (clipped[covered][:, :3] == 255).mean() > 0.05  # without a curve it would clip


def test_a_bad_environment_file_fails_when_the_renderer_is_made(gl_ctx, tmp_path):
    missing = Lighting(environment=tmp_path / "nothing.hdr")
    with pytest.raises(EnvironmentFileError, match=r"nothing\.hdr: environment file not found"):
        Renderer(gl_ctx, RenderSettings(8, 8, shade="lit", lighting=missing))
    # Views that show data, not light, never read the environment.
    Renderer(gl_ctx, RenderSettings(8, 8, shade="unlit", lighting=missing)).release()


@pytest.fixture(scope="module")
def white_environment(tmp_path_factory):
    """Radiance 1 from every direction: every prefiltered level and the irradiance are 1 too."""
    path = tmp_path_factory.mktemp("env") / "white.exr"
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, {"RGB": np.ones((64, 128, 3), np.float32)}).write(str(path))
    return path


def environment_fresnel(n_dot_v: float, roughness: float, f0: float, specular_weight: float = 1.0) -> float:
    """The Khronos sample viewer's getIBLGGXFresnel (Fdez-Aguera 2019) in numpy, reading the
    shipped BRDF table as the shader does: the roughness's row, linear between column centres."""
    row = brdf_row(brdf_lut(), roughness)
    centres = (np.arange(len(row)) + 0.5) / len(row)
    scale, bias = (np.interp(n_dot_v, centres, row[:, k]) for k in (0, 1))
    k_s = f0 + (max(1.0 - roughness, f0) - f0) * (1.0 - n_dot_v) ** 5
    single = specular_weight * (k_s * scale + bias)
    missing = 1.0 - (scale + bias)
    average = specular_weight * (f0 + (1.0 - f0) / 21.0)
    return single + missing * single * average / (1.0 - average * missing)


@pytest.mark.parametrize("textured", [False, True], ids=["cube", "mip-chain"])
def test_a_rough_white_metal_reflects_all_of_a_uniform_environment(gl_ctx, white_environment, textured):
    # For F0 = 1 the multiple-scattering term adds back exactly what the single-scattering table
    # misses: E = scale + bias, F_avg = 1, so FssEss + FmsEms = E + (1 - E) E / E = 1 at every n.v.
    # A single-scattering split sum would show only E, about 0.5 at roughness 1 (less at grazing).
    ball = sphere(MaterialData(base_color=(1.0, 1.0, 1.0, 1.0), metallic=1.0, roughness=1.0))
    if textured:
        ball = with_white_metallic_roughness_map(ball)
    lighting = Lighting(environment=white_environment, lights=("environment",))
    image = render(gl_ctx, [ball], lighting=lighting, film=LINEAR_NONE)
    inside = np.hypot(*np.mgrid[-SIZE / 2 + 0.5 : SIZE / 2, -SIZE / 2 + 0.5 : SIZE / 2]) < RADIUS_PIXELS - 1
    np.testing.assert_allclose(image[inside][:, :3], 1.0, atol=5e-3)


@pytest.mark.parametrize("textured", [False, True], ids=["cube", "mip-chain"])
@pytest.mark.parametrize("tilt", [60.0, 75.0, 84.0])
def test_a_smooth_dielectric_takes_the_roughness_dependent_fresnel(gl_ctx, white_environment, tilt, textured):
    # A black dielectric shows only its reflection: under radiance 1 the pixel is the Fresnel factor
    # itself. A square at the image centre, turned by ``tilt`` about x, has n.v = cos(tilt) there
    # (the camera looks along -z); its pixel must be the reference formula's, which at grazing
    # angles lifts k_S from F0 towards max(1 - roughness, F0): a mirror's edge far brighter than
    # the single-scattering F0 * scale + bias.
    angle = np.radians(tilt)
    turn = np.array([[1, 0, 0], [0, np.cos(angle), -np.sin(angle)], [0, np.sin(angle), np.cos(angle)]], np.float32)
    corners = np.float32([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]) @ turn.T
    material = MaterialData(base_color=(0.0, 0.0, 0.0, 1.0), roughness=0.0)
    square = MeshData(corners, np.array([0, 1, 2, 0, 2, 3], np.uint32), material, normals=np.tile(turn[:, 2], (4, 1)))
    if textured:
        square = with_white_metallic_roughness_map(square)  # roughness 0 x 1, metallic 0 x 1
    lighting = Lighting(environment=white_environment, lights=("environment",))
    centre = render(gl_ctx, [square], lighting=lighting, film=LINEAR_NONE)[SIZE // 2 - 1 : SIZE // 2 + 1, SIZE // 2]
    expected = environment_fresnel(np.cos(angle), 0.0, 0.04)
    np.testing.assert_allclose(centre[:, :3], expected, rtol=1e-2, atol=2e-3)


SUN = np.array([0.8, 0.3, 0.5]) / np.linalg.norm([0.8, 0.3, 0.5])  # its horizon crosses the visible half


@pytest.fixture(scope="module")
def sun_environment(tmp_path_factory):
    """A sun disc of radiance 1e4 on 0.1 % of the sphere over a sky of 1: hot pixels, the fine cube."""
    path = tmp_path_factory.mktemp("env") / "sun.exr"
    inside = equirect_directions(256, 512) @ SUN > 1.0 - 0.002
    rgb = np.where(inside[..., None], 1e4, 1.0).astype(np.float32) * np.ones(3, np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, {"RGB": rgb}).write(str(path))
    return path


def sphere_normals() -> tuple[np.ndarray, np.ndarray]:
    """Each pixel's unit sphere normal where its camera ray meets the sphere, and where it does."""
    f = PROJECTION[0, 0]
    centres = (np.arange(SIZE) + 0.5) / SIZE * 2.0 - 1.0
    x, y = np.meshgrid(centres / f, -centres / f)
    rays = np.stack([x, y, -np.ones_like(x)], -1)
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    origin = np.array([0.0, 0.0, DISTANCE])
    b = rays @ origin
    disc = b * b - (origin @ origin - 1.0)
    hit = origin + (-b - np.sqrt(np.maximum(disc, 0.0)))[..., None] * rays
    return hit, disc > 0.05  # away from the silhouette, where a pixel straddles the edge


def test_the_diffuse_light_of_a_small_sun_is_the_irradiance_cubes(gl_ctx, sun_environment):
    # A white Lambert sphere with no specular (F0 0, weight 0) under the environment alone shows
    # E(n) / pi: the vertex stage's cube lookup must be prefilter.sample_cube's (same faces, same
    # seams), which is within 1 % of the brute-force integral; 9 SH terms were 67 % off on average
    # on this map. (The per-pixel path is held to the per-vertex one above.)
    from skinrender.renderer.prefilter import environment_key, prefiltered_environment, sample_cube

    material = MaterialData(base_color=(1.0, 1.0, 1.0, 1.0), dielectric_f0=(0.0, 0.0, 0.0), specular_weight=0.0)
    ball = sphere(material, rings=96, segments=192)
    lighting = Lighting(environment=sun_environment, lights=("environment",))
    image = render(gl_ctx, [ball], lighting=lighting, film=LINEAR_NONE)[..., :3]
    normals, covered = sphere_normals()
    cube = prefiltered_environment(environment_key(sun_environment)).irradiance
    assert cube.shape[1] > 32  # the map's sun made the fine cube
    expected = sample_cube(cube, normals[covered])
    error = np.abs(image[covered] - expected) / expected
    # Facets and the interpolation across them, not the light, set the tail: pixels by the sun's
    # horizon, where E bends sharply (measured: median 0.05 %, 90th percentile 0.14 %, max 5 %).
    assert np.median(error) < 0.002 and np.percentile(error, 90) < 0.005 and error.max() < 0.1
