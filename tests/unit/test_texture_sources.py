"""EXT_texture_webp is read before the fallback; KHR_texture_basisu (KTX2) falls back or, without the
optional transcoder, is refused by name."""

from __future__ import annotations

import numpy as np
import pytest

from fixtures import builders
from fixtures.textured import CHECKER, KTX2, png, textured_quad, webp
from skinrender.errors import GltfLoadError, GltfValidationError, UnsupportedFeatureError
from skinrender.gltf import load_asset

OTHER = 255 - CHECKER  # a fallback that differs from the WebP everywhere


@pytest.fixture
def no_decoder(monkeypatch):
    """Load as where the optional KTX2 transcoder (opengl_basisu) is not installed."""
    monkeypatch.setattr("skinrender.gltf.load.installed", lambda: False)


def load(tmp_path, *args):
    return load_asset(builders.save_dict(*textured_quad(*args), tmp_path, "quad", "glb"))


def test_webp_source_is_read_before_the_fallback(tmp_path):
    asset = load(
        tmp_path,
        [(png(OTHER), "image/png"), (webp(CHECKER), "image/webp")],
        {"source": 0, "extensions": {"EXT_texture_webp": {"source": 1}}},
        ["EXT_texture_webp"],
        [],
    )
    ref = asset.materials[0].base_color_texture
    assert ref.image == 1
    np.testing.assert_array_equal(asset.images[1].pixels[..., :3], CHECKER)  # lossless WebP: exact
    np.testing.assert_array_equal(asset.images[1].pixels[..., 3], 255)
    assert asset.images[0].pixels.shape == (0, 0, 4)  # the unread fallback is not decoded
    assert asset.warnings == ()


def test_required_webp_without_a_fallback_loads(tmp_path):
    asset = load(
        tmp_path,
        [(webp(CHECKER), "image/webp")],
        {"extensions": {"EXT_texture_webp": {"source": 0}}},
        ["EXT_texture_webp"],
        ["EXT_texture_webp"],
    )
    np.testing.assert_array_equal(asset.images[asset.materials[0].base_color_texture.image].pixels[..., :3], CHECKER)


def test_used_basisu_with_a_fallback_reads_the_fallback_with_one_warning(tmp_path, no_decoder):
    asset = load(
        tmp_path,
        [(KTX2, "image/ktx2"), (png(CHECKER), "image/png")],
        {"source": 1, "extensions": {"KHR_texture_basisu": {"source": 0}}},
        ["KHR_texture_basisu"],
        [],
    )
    assert asset.materials[0].base_color_texture.image == 1
    np.testing.assert_array_equal(asset.images[1].pixels[..., :3], CHECKER)
    assert asset.images[0].pixels.shape == (0, 0, 4)
    assert asset.warnings == ("extensionsUsed: 'KHR_texture_basisu' is not supported and is ignored",)


def test_required_basisu_is_refused_by_name(tmp_path, no_decoder):
    with pytest.raises(UnsupportedFeatureError) as info:
        load(
            tmp_path,
            [(KTX2, "image/ktx2")],
            {"extensions": {"KHR_texture_basisu": {"source": 0}}},
            ["KHR_texture_basisu"],
            ["KHR_texture_basisu"],
        )
    assert str(info.value).endswith(
        "requires extension 'KHR_texture_basisu', which skinrender does not support: textures[0] (images[0]) "
        "is KTX2 (Basis Universal) and cannot be decoded without the optional transcoder: install it "
        "(pip install 'skinrender[ktx2]') or re-export with PNG, JPEG or WebP textures "
        "(`skinrender info` still describes the file)"
    )
    assert info.value.exit_code == 2


def test_a_ktx2_image_a_texture_must_read_is_refused_naming_basisu(tmp_path, no_decoder):
    with pytest.raises(
        UnsupportedFeatureError,
        match=r"images\[0\]: is a KTX2 \(Basis Universal\) image; skinrender does not "
        r"support KHR_texture_basisu",
    ) as info:
        load(tmp_path, [(KTX2, "image/ktx2")], {"source": 0}, [], [])
    assert info.value.exit_code == 2


def test_a_webp_source_out_of_range_is_a_validation_error(tmp_path):
    with pytest.raises(
        GltfValidationError, match=r"textures\[0\]\.extensions\.EXT_texture_webp\.source: index 5 out of range"
    ):
        load(
            tmp_path,
            [(png(CHECKER), "image/png")],
            {"source": 0, "extensions": {"EXT_texture_webp": {"source": 5}}},
            ["EXT_texture_webp"],
            [],
        )


def test_a_corrupt_webp_names_the_image(tmp_path):
    broken = webp(CHECKER)[:30]
    with pytest.raises(GltfLoadError, match=r"images\[1\]: cannot decode the image"):
        load(
            tmp_path,
            [(png(CHECKER), "image/png"), (broken, "image/webp")],
            {"source": 0, "extensions": {"EXT_texture_webp": {"source": 1}}},
            ["EXT_texture_webp"],
            [],
        )
