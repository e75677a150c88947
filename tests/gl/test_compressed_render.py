"""Compressed variants render like their uncompressed originals, within the `skinrender diff` thresholds.

The variants are the gltf-transform outputs in tests/fixtures/compressed/ (Draco, meshopt with every
filter) and the WebP texture of tests/fixtures/textured.py; each is rendered beside its original with
the same explicit camera, so only the decoded data can differ.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np
import pytest

import skinrender
from skinrender.golden.compare import Thresholds, compare_images
from tests.fixtures import builders
from tests.fixtures.textured import CHECKER, GRADIENT, KTX2, png, textured_quad, webp

pytestmark = pytest.mark.gl

COMPRESSED = Path(__file__).resolve().parents[1] / "fixtures" / "compressed"
DANCER = str(resources.files("skinrender") / "data" / "dancer.glb")
KHRONOS = Path(__file__).resolve().parents[3] / "shared"
SIZE = (64, 64)


def render(path, anim, time, camera, shade="lit"):
    return skinrender.render_frame(str(path), anim, time, size=SIZE, shade=shade, msaa=0, **camera)


def assert_same_picture(original: np.ndarray, variant: np.ndarray, min_coverage: float) -> None:
    # The model must fill part of the frame, or two empty images would pass.
    coverage = float((np.abs(original.astype(int) - original[0, 0].astype(int)).max(-1) > 16).mean())
    assert coverage > min_coverage
    metrics = compare_images(original, variant, Thresholds())
    assert metrics.passed, metrics.describe(Thresholds())


DANCER_CAMERA = {"camera": (0.0, 1.0, 3.5), "target": (0.0, 0.9, 0.0)}


@pytest.mark.parametrize("variant", ["dancer_draco", "dancer_meshopt"])
@pytest.mark.parametrize("shade", ["lit", "unlit"])
def test_compressed_dancer_renders_like_the_original(variant, shade):
    for anim, time in (("hip-hop", 0.5), ("flair", 1.0)):
        assert_same_picture(
            render(DANCER, anim, time, DANCER_CAMERA, shade),
            render(COMPRESSED / f"{variant}.glb", anim, time, DANCER_CAMERA, shade),
            0.05,
        )


STRIP_CAMERA = {"camera": (0.5, 1.0, 4.0), "target": (0.5, 1.0, 0.0)}


@pytest.mark.parametrize("variant", ["strip_draco", "strip_meshopt", "tristrip_meshopt"])
def test_compressed_strip_renders_like_the_original(tmp_path, variant):
    # tristrip_meshopt is the same strip drawn as one TRIANGLE_STRIP (INDICES codec): same picture.
    original = builders.save(builders.two_bone_strip(), tmp_path, "strip")
    for time in (0.0, 0.5, 1.0):
        assert_same_picture(
            render(original, "bend", time, STRIP_CAMERA, "unlit"),
            render(COMPRESSED / f"{variant}.glb", "bend", time, STRIP_CAMERA, "unlit"),
            0.05,
        )


@pytest.mark.parametrize("variant", ["morph_draco", "morph_meshopt"])
def test_compressed_morph_target_renders_like_the_original(tmp_path, variant):
    original = builders.save(builders.morph_target(), tmp_path, "morph")
    camera = {"camera": (2.5, 1.5, 2.5), "target": (0.5, 0.5, 0.25)}
    for time in (0.0, 1.0):
        assert_same_picture(
            render(original, "lift", time, camera, "normals"),
            render(COMPRESSED / f"{variant}.glb", "lift", time, camera, "normals"),
            0.05,
        )


TEXTURE_VARIANTS = {
    # name: (images, textures[0], extensionsUsed = extensionsRequired)
    "png": ([(png(CHECKER), "image/png")], {"source": 0}, []),
    "webp": (
        [(webp(CHECKER), "image/webp")],
        {"extensions": {"EXT_texture_webp": {"source": 0}}},
        ["EXT_texture_webp"],
    ),
    "basisu_with_png_fallback": (
        [(KTX2, "image/ktx2"), (png(CHECKER), "image/png")],
        {"source": 1, "extensions": {"KHR_texture_basisu": {"source": 0}}},
        None,
    ),
}


@pytest.mark.parametrize("variant", ["webp", "basisu_with_png_fallback"])
def test_texture_variants_render_like_the_png(tmp_path, variant):
    camera = {"camera": (0.5, 0.5, 1.2), "target": (0.5, 0.5, 0.0)}
    frames = []
    for name in ("png", variant):
        images, texture, required = TEXTURE_VARIANTS[name]
        used = required if required is not None else ["KHR_texture_basisu"]
        doc, blob = textured_quad(images, texture, used, required or [])
        frames.append(render(builders.save_dict(doc, blob, tmp_path, name, "glb"), None, 0.0, camera, "unlit"))
    assert_same_picture(*frames, 0.3)
    assert len(np.unique(frames[0][32, :, :3], axis=0)) >= 4  # the checker's columns show, not one flat colour


@pytest.mark.parametrize("codec", ["etc1s", "uastc"])
def test_a_ktx2_texture_renders_like_its_png_source(tmp_path, codec):
    pytest.importorskip("opengl_basisu")  # the optional KTX2 transcoder
    ktx2 = (Path(__file__).resolve().parents[1] / "fixtures" / "ktx2" / f"gradient_{codec}.ktx2").read_bytes()
    camera = {"camera": (0.5, 0.5, 1.2), "target": (0.5, 0.5, 0.0)}
    frames = []
    for name, image in (("png", (png(GRADIENT), "image/png")), (codec, (ktx2, "image/ktx2"))):
        texture = {"source": 0} if name == "png" else {"extensions": {"KHR_texture_basisu": {"source": 0}}}
        used = [] if name == "png" else ["KHR_texture_basisu"]
        doc, blob = textured_quad([image], texture, used, used)
        frames.append(render(builders.save_dict(doc, blob, tmp_path, name, "glb"), None, 0.0, camera, "unlit"))
    original, decoded = (frame.astype(np.float64) for frame in frames)
    assert (np.abs(original - original[0, 0]).max(-1) > 16).mean() > 0.3  # the quad fills the frame
    # within the codec's loss on the texture itself (ETC1S 32.2 dB, UASTC 39.4: test_ktx2_decode)
    assert 10 * np.log10(255**2 / ((original - decoded) ** 2).mean()) >= {"etc1s": 30.0, "uastc": 36.0}[codec]
    assert len(np.unique(frames[1][32, :, :3], axis=0)) >= 5  # the gradient shows, not one flat colour


CESIUM_DRACO = KHRONOS / "khronos" / "CesiumMan-Draco" / "CesiumMan.gltf"
CESIUM = KHRONOS / "models" / "CesiumMan.glb"


@pytest.mark.models
@pytest.mark.skipif(not (CESIUM_DRACO.is_file() and CESIUM.is_file()), reason=f"{CESIUM_DRACO} or {CESIUM} not present")
@pytest.mark.parametrize("time", [0.0, 1.25])
def test_cesium_man_draco_renders_like_cesium_man(time):
    # Geometry, skinning and normals in small views. ("joints" is left out: it colours each
    # triangle by its provoking vertex, and Draco rotates triangles' corners.)
    camera = {"azimuth": 30.0, "elevation": 10.0}
    for shade in ("mask", "normals", "weights"):
        assert_same_picture(
            render(CESIUM, "animation_0", time, camera, shade),
            render(CESIUM_DRACO, "animation_0", time, camera, shade),
            0.05,
        )
    # The textured, lit picture as `skinrender render` makes it by default (1280x720, MSAA 4, the
    # auto camera), at `skinrender diff`'s default thresholds. (At 64x64 without MSAA a pixel is one
    # sample of the logo, and the file's 10-bit texture coordinates, up to 0.7 texel off, flip a few.)
    assert_same_picture(
        skinrender.render_frame(str(CESIUM), "animation_0", time),
        skinrender.render_frame(str(CESIUM_DRACO), "animation_0", time),
        0.05,
    )
