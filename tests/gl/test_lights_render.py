"""The lit view's lights on the GPU: the file's punctual lights fall off as KHR_lights_punctual
says (range, spot cones, lux and candela), and --lights turns the environment, the key light (and
with it the ground's shadow) and the file's lights on and off.

The scene is fixtures.lights' white Lambert panel (x, y in [-1, 1] at z = 0, facing +z), seen
head-on as tests/gl/panels.py sees it, so pixel (row, col) shows a known panel point and a light of
irradiance E there shows E / pi, worked out here from the extension's formulas.
"""

from __future__ import annotations

import math

import imageio.v3 as iio
import numpy as np
import pytest
from panels import PROJECTION, VIEW, pixel_points

from fixtures import builders
from fixtures.lights import LAMBERT, lit_panel
from skinrender import drawlist
from skinrender.anim.timeline import Timeline
from skinrender.gltf import load_asset
from skinrender.maths.transform import look_at
from skinrender.posing import world_poses
from skinrender.renderer.lighting import Lighting
from skinrender.renderer.renderer import Renderer
from skinrender.renderer.scene import Draw, FrameInputs, Ground, RenderSettings

pytestmark = pytest.mark.gl

SIZE = 48
RTOL, ATOL = 3e-3, 2e-3  # the linear scene target holds half floats


def render(ctx, asset, lights, *, view=VIEW, floor=None, **settings):
    """The asset's rest pose, lit by ``lights`` (Lighting.lights), as linear premultiplied RGBA;
    ``floor``: FrameInputs.ground, for a renderer made with a ``ground``."""
    draw_list = drawlist.build_draw_list(asset)
    world, _, _ = world_poses(asset, Timeline(()), np.zeros(1))
    frame_lights = drawlist.frame_lights(asset, world)[0] if asset.lights else None
    options = {"msaa": 0, "output": "linear", "background": (0, 0, 0, 1), **settings}
    with Renderer(ctx, RenderSettings(SIZE, SIZE, lighting=Lighting(lights=lights), **options)) as renderer:
        renderer.upload(draw_list.meshes)
        frame = FrameInputs(
            drawlist.frame_matrices(asset, draw_list, world)[0],
            view,
            PROJECTION,
            tuple(Draw(item.mesh, item.offset) for item in draw_list.items),
            ground=floor,
            lights=frame_lights,
        )
        return renderer.draw(frame).rgba


def load(tmp_path, lights, placements, material=None):
    doc, blob = lit_panel(lights, placements, material)
    return load_asset(builders.save_dict(doc, blob, tmp_path, f"lit{len(list(tmp_path.iterdir()))}", "glb"))


def point_irradiance(intensity, height, x, y, reach=None):
    """E at panel point (x, y) from a point light at (0, 0, height): I cos / d^2, range-attenuated."""
    d2 = x**2 + y**2 + height**2
    window = 1.0 if reach is None else np.clip(1.0 - (np.sqrt(d2) / reach) ** 4, 0.0, 1.0)
    return intensity * window / d2 * (height / np.sqrt(d2))


def test_a_point_light_falls_off_as_the_inverse_square_and_ends_at_its_range(gl_ctx, tmp_path):
    height, reach, intensity = 0.5, 1.2, 2.0
    asset = load(tmp_path, [{"type": "point", "intensity": intensity, "range": reach}], [{"light": 0, "translation": [0, 0, height]}])  # fmt: skip
    rgba = render(gl_ctx, asset, ("file",))
    x, y = pixel_points(SIZE)
    expected = point_irradiance(intensity, height, x, y, reach) / math.pi
    np.testing.assert_allclose(rgba[..., 0], expected, rtol=RTOL, atol=ATOL)
    # Two distances: the ratio is the formula's, not plain 1 / d^2 (the range window closes in).
    near, far = (SIZE // 2, SIZE // 2), (SIZE // 2, int(SIZE * 0.85))
    ratio = rgba[far + (0,)] / rgba[near + (0,)]
    assert ratio == pytest.approx(expected[far] / expected[near], rel=0.01)
    assert ratio < 0.9 * (point_irradiance(1, height, x, y)[far] / point_irradiance(1, height, x, y)[near])
    # Beyond the range: no light at all.
    beyond = np.hypot(x, y) ** 2 + height**2 > (reach * 1.02) ** 2
    assert beyond.any() and (rgba[beyond, :3] == 0).all()


def spot_factor(cos_angle, inner, outer):
    """KHR_lights_punctual's angular attenuation, written out from the extension's text."""
    scale = 1.0 / max(0.001, math.cos(inner) - math.cos(outer))
    offset = -math.cos(outer) * scale
    return np.clip(cos_angle * scale + offset, 0.0, 1.0) ** 2


def test_a_spot_light_is_full_inside_its_inner_cone_dark_outside_its_outer_and_smooth_between(gl_ctx, tmp_path):
    height, inner, outer, intensity = 1.0, 0.25, 0.6, 3.0
    light = {"type": "spot", "intensity": intensity, "color": [1, 0.5, 0.25],
             "spot": {"innerConeAngle": inner, "outerConeAngle": outer}}  # fmt: skip
    asset = load(tmp_path, [light], [{"light": 0, "translation": [0, 0, height]}])  # shines along -Z: at the panel
    rgba = render(gl_ctx, asset, ("file",))
    x, y = pixel_points(SIZE)
    angle = np.arctan2(np.hypot(x, y), height)
    full = point_irradiance(intensity, height, x, y) / math.pi
    expected = full * spot_factor(np.cos(angle), inner, outer)
    for channel, colour in enumerate((1.0, 0.5, 0.25)):
        np.testing.assert_allclose(rgba[..., channel], colour * expected, rtol=RTOL, atol=ATOL)
    inside, outside = angle < inner * 0.98, angle > outer * 1.02
    between = ~inside & ~outside
    assert inside.any() and outside.any() and between.any()
    np.testing.assert_allclose(rgba[inside, 0], full[inside], rtol=RTOL)  # the point light's, uncut
    assert (rgba[outside, :3] == 0).all()
    cut = rgba[between, 0] / full[between]
    assert cut.min() < 0.2 and cut.max() > 0.8 and ((cut > 0) & (cut < 1)).mean() > 0.5  # a soft edge


def test_a_directional_light_gives_its_lux_times_the_cosine(gl_ctx, tmp_path):
    tilt = math.radians(60.0)  # about +X: -Z turns to (0, sin, -cos) ... towards +y and into the panel
    rotation = [math.sin(tilt / 2), 0.0, 0.0, math.cos(tilt / 2)]
    asset = load(tmp_path, [{"type": "directional", "intensity": 4.0}], [{"light": 0, "rotation": rotation}])
    rgba = render(gl_ctx, asset, ("file",))
    np.testing.assert_allclose(rgba[..., :3], 4.0 * math.cos(tilt) / math.pi, rtol=RTOL)


def test_no_lights_leave_only_what_glows(gl_ctx, tmp_path):
    glowing = {**LAMBERT, "emissiveFactor": [0.25, 0.5, 0.75]}
    placements = [{"light": 0, "translation": [0, 0, 1]}]
    asset = load(tmp_path, [{"type": "point", "intensity": 5}], placements, glowing)
    np.testing.assert_allclose(render(gl_ctx, asset, ())[..., :3], np.broadcast_to([0.25, 0.5, 0.75], (SIZE, SIZE, 3)))
    dark = load(tmp_path, [{"type": "point", "intensity": 5}], placements)
    assert (render(gl_ctx, dark, ())[..., :3] == 0).all()


def test_the_key_light_and_the_environment_add_up_and_each_can_be_left_out(gl_ctx, tmp_path):
    shiny = {"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.6, 0.4, 1], "metallicFactor": 0.3, "roughnessFactor": 0.5}}  # fmt: skip
    asset = load(tmp_path, [{"type": "point", "intensity": 5}], [{"light": 0, "translation": [0, 0, 1]}], shiny)
    both = render(gl_ctx, asset, ("environment", "key"))
    environment = render(gl_ctx, asset, ("environment",))
    key = render(gl_ctx, asset, ("key",))
    assert environment[..., :3].mean() > 0.02 and key[..., :3].mean() > 0.02
    np.testing.assert_allclose(both[..., :3], environment[..., :3] + key[..., :3], rtol=RTOL, atol=ATOL)
    # The file's light is the third term, and the default leaves it out.
    every = render(gl_ctx, asset, ("environment", "key", "file"))
    assert (every[..., :3] > both[..., :3] + 0.01).mean() > 0.5
    np.testing.assert_array_equal(render(gl_ctx, asset, Lighting().lights), both)


def test_the_ground_shadow_is_the_key_lights(gl_ctx, tmp_path):
    asset = load(tmp_path, [{"type": "point"}], [{"light": 0, "translation": [0, 0, 1]}])
    view = look_at((0.0, 2.5, 6.0), (0.0, -0.5, 0.0), (0.0, 1.0, 0.0)).astype(np.float32)
    ground = Ground(-1.0, (0.0, 0.0, 0.0), 1.5)
    alphas = {}
    for lights in (("environment", "key"), ("environment", "file")):
        rgba = render(gl_ctx, asset, lights, view=view, floor=ground, ground="shadow", background=(0, 0, 0, 0))
        alphas[lights] = rgba[..., 3][rgba[..., 3] < 0.99]  # the floor's pixels, not the panel's
    assert alphas[("environment", "key")].max() > 0.2  # the catcher's shadow
    assert alphas[("environment", "file")].size and alphas[("environment", "file")].max() == 0.0


def test_the_command_line_renders_the_files_lights_on_request(tmp_path):
    from skinrender.cli import main

    doc, blob = lit_panel(
        [{"type": "point", "intensity": 1.0, "range": 1.2}], [{"light": 0, "translation": [0, 0, 0.5]}]
    )
    model = builders.save_dict(doc, blob, tmp_path, "lamp", "glb")
    head_on = ["--camera", "0,0,3", "--target", "0,0,0", "--fov", str(math.degrees(2 * math.atan(1 / 3)))]
    common = [str(model), *head_on, "--size", "32x32", "--msaa", "0", "--background", "#000000", "--quiet"]
    images = {}
    for lights in ("none", "file", "environment,key"):
        out = tmp_path / f"{lights.replace(',', '_')}.png"
        assert main(["render", *common, "--lights", lights, "--out", str(out), "--tonemap", "none"]) == 0
        images[lights] = iio.imread(out)[..., :3].astype(int)
    assert images["none"].max() == 0
    lit = images["file"][..., 0]
    assert lit[16, 16] > 200 and lit[0, 0] == 0  # bright under the lamp, dark beyond its range
    assert (images["environment,key"] != images["file"]).any()


def test_the_files_lights_light_the_floor_too(gl_ctx, tmp_path):
    # A point light 0.3 above the floor, in front of the panel: only it lights the floor here.
    asset = load(tmp_path, [{"type": "point", "intensity": 2}], [{"light": 0, "translation": [0, -0.7, 1.5]}])
    view = look_at((0.0, 2.5, 6.0), (0.0, -0.5, 0.0), (0.0, 1.0, 0.0)).astype(np.float32)
    ground = Ground(-1.0, (0.0, 0.0, 0.0), 1.5)
    lit, dark = (
        render(gl_ctx, asset, lights, view=view, floor=ground, ground="floor", background=(0, 0, 0, 0))
        for lights in (("file",), ())
    )
    floor = (dark[..., 3] > 0.5) & (dark[..., 3] < 0.99)  # the floor's fading disc, not the panel
    assert floor.any() and (dark[floor, :3] == 0).all()
    assert lit[floor, :3].max() > 0.05
