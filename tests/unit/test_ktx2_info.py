"""A KTX2-textured (KHR_texture_basisu) file without the optional transcoder: ``info`` describes it
from the KTX2 headers (exit 0, with a warning), ``render`` refuses it in one line naming the
texture; ``info`` lists occlusion textures."""

from __future__ import annotations

import json

import pytest

from skinrender.cli import main
from skinrender.gltf.texture_sources import ktx2_summary
from tests.fixtures import builders
from tests.fixtures.textured import CHECKER, KTX2, ktx2_header, png, textured_quad

ONLY_BASISU = {"extensions": {"KHR_texture_basisu": {"source": 0}}}
BASISU = ["KHR_texture_basisu"]


@pytest.fixture
def no_decoder(monkeypatch):
    """Load as where the optional KTX2 transcoder (opengl_basisu) is not installed."""
    monkeypatch.setattr("skinrender.gltf.load.installed", lambda: False)


def save(tmp_path, images, texture, used, required, occlusion=True) -> str:
    doc, blob = textured_quad(images, texture, used, required)
    if occlusion:
        doc["materials"][0]["occlusionTexture"] = {"index": 0}
    return str(builders.save_dict(doc, blob, tmp_path, "quad", "glb"))


@pytest.mark.parametrize(
    ("header", "summary"),
    [
        (ktx2_header(64, 32, 1, etc1s=True), "KTX2 64x32, 1 level, ETC1S"),
        (ktx2_header(256, 128, 9, etc1s=False), "KTX2 256x128, 9 levels, UASTC"),
        (KTX2[:30], "KTX2, header truncated"),
    ],
)
def test_the_ktx2_header_gives_size_levels_and_codec(header, summary):
    assert ktx2_summary(header) == summary


def test_info_describes_a_file_that_requires_basisu(tmp_path, capsys, no_decoder):
    path = save(tmp_path, [(ktx2_header(64, 32, 1, etc1s=True), "image/ktx2")], ONLY_BASISU, BASISU, BASISU)
    assert main(["info", path, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["images"] == [{"index": 0, "name": "image_0", "format": "KTX2 64x32, 1 level, ETC1S"}]
    assert info["materials"][0]["textures"] == ["base_color", "occlusion"]
    assert (
        "images[0]: KTX2 64x32, 1 level, ETC1S (KHR_texture_basisu) cannot be decoded without the optional "
        "transcoder (pip install 'skinrender[ktx2]'): render refuses it" in info["warnings"]
    )
    assert main(["info", path]) == 0
    out = capsys.readouterr().out
    assert "KTX2 64x32, 1 level, ETC1S" in out and "textures: base_color, occlusion" in out
    assert "warning: images[0]: KTX2 64x32" in out


def test_info_describes_a_basisu_image_behind_a_png_fallback_without_refusing(tmp_path, capsys, no_decoder):
    path = save(
        tmp_path,
        [(ktx2_header(8, 8, 4, etc1s=False), "image/ktx2"), (png(CHECKER), "image/png")],
        {"source": 1, **ONLY_BASISU},
        BASISU,
        [],
    )
    assert main(["info", path, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert [image["format"] for image in info["images"]] == ["KTX2 8x8, 4 levels, UASTC", "8x8"]
    assert not any("render refuses" in w for w in info["warnings"])  # render reads the PNG


def test_render_refuses_basisu_in_one_line_naming_the_texture(tmp_path, capsys, no_decoder):
    path = save(tmp_path, [(ktx2_header(64, 32, 1, etc1s=True), "image/ktx2")], ONLY_BASISU, BASISU, BASISU)
    assert main(["render", path, "--out", str(tmp_path / "a.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "textures[0] (images[0]) is KTX2 (Basis Universal) and cannot be decoded" in err
    assert "pip install 'skinrender[ktx2]'" in err and "re-export with PNG, JPEG or WebP textures" in err
    assert not (tmp_path / "a.png").exists()


def test_info_lists_a_png_occlusion_texture(tmp_path, capsys):
    path = save(tmp_path, [(png(CHECKER), "image/png")], {"source": 0}, [], [])
    assert main(["info", path, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["materials"][0]["textures"] == ["base_color", "occlusion"]
    assert info["images"] == [{"index": 0, "name": "image_0", "format": "8x8"}]
