"""KHR_texture_basisu with the optional transcoder (opengl_basisu): ETC1S and UASTC files made by
Basis Universal's encoder (fixtures/ktx2/make_ktx2.py) decode to their source within the codec's loss."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from skinrender.cli import main
from skinrender.errors import GltfLoadError, ResourceLimitError, UnsupportedFeatureError
from skinrender.gltf import load_asset
from skinrender.limits import Limits
from tests.fixtures import builders
from tests.fixtures.textured import GRADIENT, textured_quad

basisu = pytest.importorskip("opengl_basisu")

KTX2_FILES = Path(__file__).resolve().parents[1] / "fixtures" / "ktx2"
BASISU = ["KHR_texture_basisu"]
# The codecs' loss on GRADIENT (RGB PSNR in dB): ETC1S measures 32.2 at quality 128, UASTC 39.4.
MIN_PSNR = {"etc1s": 30.0, "uastc": 36.0}


def quad_with(tmp_path, data: bytes) -> str:
    doc, blob = textured_quad(
        [(data, "image/ktx2")], {"extensions": {"KHR_texture_basisu": {"source": 0}}}, BASISU, BASISU
    )
    return str(builders.save_dict(doc, blob, tmp_path, "quad", "glb"))


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(((a.astype(np.float64) - b.astype(np.float64)) ** 2).mean())
    return 10.0 * np.log10(255.0**2 / mse)


@pytest.mark.parametrize("codec", ["etc1s", "uastc"])
def test_a_ktx2_texture_decodes_to_its_source_within_the_codecs_loss(tmp_path, codec):
    asset = load_asset(quad_with(tmp_path, (KTX2_FILES / f"gradient_{codec}.ktx2").read_bytes()))
    image = asset.images[asset.materials[0].base_color_texture.image]
    assert image.pixels.shape == (32, 32, 4)
    assert psnr(image.pixels[..., :3], GRADIENT) >= MIN_PSNR[codec]
    assert psnr(image.pixels[..., :3], GRADIENT[::-1]) < 20.0  # row 0 at the top, as PNG
    np.testing.assert_array_equal(image.pixels[..., 3], 255)
    assert image.ktx2 == f"KTX2 32x32, 1 level, {codec.upper()}"
    assert asset.warnings == ()  # the required extension is supported


def test_info_on_a_decodable_ktx2_file_warns_nothing(tmp_path, capsys):
    path = quad_with(tmp_path, (KTX2_FILES / "gradient_etc1s.ktx2").read_bytes())
    assert main(["info", path, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["images"][0]["format"] == "KTX2 32x32, 1 level, ETC1S"
    assert info["warnings"] == []


@pytest.mark.parametrize("cut", [60, 200, -40])
def test_damaged_ktx2_data_names_the_image(tmp_path, cut):
    data = (KTX2_FILES / "gradient_uastc.ktx2").read_bytes()
    with pytest.raises(GltfLoadError, match=r"images\[0\]: cannot decode the KTX2 image") as info:
        load_asset(quad_with(tmp_path, data[:cut]))
    assert info.value.exit_code == 2


def test_the_pixel_budget_is_checked_from_the_header_before_transcoding(tmp_path, monkeypatch):
    def transcode(*args, **kwargs):
        raise AssertionError("transcoded before the budget was checked")

    monkeypatch.setattr(basisu.Texture, "transcode", transcode)
    path = quad_with(tmp_path, (KTX2_FILES / "gradient_etc1s.ktx2").read_bytes())
    with pytest.raises(
        ResourceLimitError, match=r"images\[0\]: 1,024 pixels is more than the limit max_texture_pixels"
    ):
        load_asset(path, limits=Limits(max_texture_pixels=1000))


def test_a_ktx2_image_under_a_core_source_is_refused_naming_the_extension(tmp_path):
    data = (KTX2_FILES / "gradient_etc1s.ktx2").read_bytes()
    doc, blob = textured_quad([(data, "image/ktx2")], {"source": 0}, [], [])
    with pytest.raises(UnsupportedFeatureError, match=r"images\[0\]: is a KTX2 .* core source, which must be PNG"):
        load_asset(builders.save_dict(doc, blob, tmp_path, "quad", "glb"))


def test_a_file_without_ktx2_images_loads_without_importing_the_transcoder(tmp_path):
    # Every load asks whether the transcoder is installed; importing it costs a still about 0.06 s.
    path = builders.save(builders.two_bone_strip(), tmp_path, "strip")
    code = (
        "import sys; from skinrender.gltf import load_asset; "
        f"load_asset({str(path)!r}); print('opengl_basisu' in sys.modules)"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["False"]


def test_a_transcoder_that_is_found_but_does_not_import_refuses_the_image(tmp_path, monkeypatch):
    monkeypatch.setattr("skinrender.gltf.ktx2.decoder", lambda: None)
    with pytest.raises(
        UnsupportedFeatureError, match=r"images\[0\]: .*install it \(pip install 'skinrender\[ktx2\]'\)"
    ):
        load_asset(quad_with(tmp_path, (KTX2_FILES / "gradient_etc1s.ktx2").read_bytes()))
