"""Inputs are regular files, opened once; images decode in only the formats their role may hold (issue 20).

Every case runs the command line in a subprocess with a timeout, so a regression (a FIFO that
blocks ``open``, ``/dev/zero`` read without end) fails instead of hanging the suite, and with its
address space bounded, so an endless read fails fast instead of taking the machine's memory.
"""

from __future__ import annotations

import io
import os
import resource
import stat
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import skinrender
from fixtures import builders
from fixtures.textured import CHECKER, png, textured_quad

TIMEOUT = 30  # seconds; each case takes about one (the interpreter's start)
MEMORY = 4 * 1024**3  # bytes of address space for the child: far above a refused input's needs
SOURCE = str(Path(skinrender.__file__).parents[1])


def _bounded() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))


def skinrender_cli(*args: str | Path, path: str | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [SOURCE, os.environ.get("PYTHONPATH")]))}
    if path is not None:
        env["PATH"] = path
    return subprocess.run(
        [sys.executable, "-m", "skinrender", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        env=env,
        stdin=subprocess.DEVNULL,
        preexec_fn=_bounded,
    )


def refused(result: subprocess.CompletedProcess, *facts: str) -> str:
    """The error line of a run that must exit 2 (bad input) and say every one of ``facts``."""
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    for fact in facts:
        assert fact in result.stderr, result.stderr
    return result.stderr


def fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def character_device(path: Path) -> Path:
    """``/dev/zero`` under another name, inside a folder skinrender reads (creating it needs root)."""
    if os.geteuid() != 0:
        pytest.skip("creating a character device needs root")
    os.mknod(path, stat.S_IFCHR | 0o600, os.makedev(1, 5))
    return path


@pytest.fixture
def strip(tmp_path) -> Path:
    """The two-bone strip (clip "bend") as .gltf + .bin in ``tmp_path/model``."""
    (tmp_path / "model").mkdir()
    return builders.save(builders.two_bone_strip(), tmp_path / "model", "walk", "gltf")


# -- a FIFO in each input role --------------------------------------------------------------------


def test_a_fifo_as_the_model_is_refused(tmp_path):
    model = fifo(tmp_path / "walk.glb")
    refused(skinrender_cli("info", model), f"{model}: cannot read the file: is a FIFO (named pipe)")


def test_a_fifo_as_a_buffer_is_refused(strip):
    os.remove(strip.with_suffix(".bin"))
    fifo(strip.with_suffix(".bin"))
    refused(skinrender_cli("info", strip), f"{strip}: buffers[0].uri 'walk.bin' is a FIFO (named pipe)")


def test_a_fifo_as_an_image_is_refused(tmp_path):
    doc, blob = textured_quad([(png(CHECKER), "image/png")], {"source": 0}, [], [])
    doc["images"] = [{"uri": "skin.png"}]
    model = builders.save_dict(doc, blob, tmp_path, "quad", "gltf")
    fifo(tmp_path / "skin.png")
    refused(skinrender_cli("info", model), f"{model}: images[0].uri 'skin.png' is a FIFO (named pipe)")


def test_a_fifo_as_the_timeline_file_is_refused(strip, tmp_path):
    timeline = fifo(tmp_path / "moves.toml")
    result = skinrender_cli("render", strip, "--timeline", timeline, "--out", tmp_path / "out.png", "--dry-run")
    refused(result, f"{timeline}: cannot read the timeline file: is a FIFO (named pipe)")


def test_a_fifo_as_a_clip_file_is_refused(strip, tmp_path):
    fifo(tmp_path / "wave.glb")
    timeline = tmp_path / "moves.toml"
    timeline.write_text('[[clip]]\nanim = "bend"\nstart = 0.0\nfile = "wave.glb"\n')
    result = skinrender_cli("render", strip, "--timeline", timeline, "--out", tmp_path / "out.png", "--dry-run")
    refused(result, f"{tmp_path / 'wave.glb'}: cannot read the file: is a FIFO (named pipe)")


def test_a_fifo_as_the_manifest_is_refused(tmp_path):
    manifest = fifo(tmp_path / "batch.toml")
    refused(skinrender_cli("batch", manifest), f"{manifest}: cannot read the manifest: is a FIFO (named pipe)")


@pytest.mark.parametrize("name", ["b.png", "b.exr"])
def test_a_fifo_as_a_diff_input_is_refused(tmp_path, name):
    golden = tmp_path / f"a{Path(name).suffix}"
    if golden.suffix == ".png":
        golden.write_bytes(png(CHECKER))
    else:
        exr = pytest.importorskip("OpenEXR")
        exr.File({"type": exr.scanlineimage}, {"RGB": np.zeros((4, 4, 3), np.float32)}).write(str(golden))
    actual = fifo(tmp_path / name)
    refused(skinrender_cli("diff", golden, actual), f"{actual}: is a FIFO (named pipe)")


@pytest.mark.parametrize("name", ["clip.mp4", "frame.png"])
def test_a_fifo_as_a_sheet_input_is_refused(tmp_path, name):
    given = fifo(tmp_path / name)
    refused(skinrender_cli("sheet", given, "--out", tmp_path / "review"), f"{given}: is a FIFO (named pipe)")


def test_a_fifo_video_inside_a_reviewed_folder_is_a_failed_cell_not_a_wait(tmp_path):
    (tmp_path / "outputs").mkdir()
    video = fifo(tmp_path / "outputs" / "clip.mp4")
    result = skinrender_cli("sheet", tmp_path / "outputs", "--out", tmp_path / "review")
    assert result.returncode == 0, result.stderr
    page = (tmp_path / "review" / "index.html").read_text()
    assert "is a FIFO (named pipe)" in page and str(video.name) in page


# -- /dev/zero: st_size 0, endless ----------------------------------------------------------------


def test_dev_zero_as_the_model_is_refused_at_once():
    refused(skinrender_cli("info", "/dev/zero"), "/dev/zero: cannot read the file: is a character device")


def test_a_character_device_as_a_buffer_is_refused_at_once(strip):
    os.remove(strip.with_suffix(".bin"))
    character_device(strip.with_suffix(".bin"))
    result = skinrender_cli("info", strip)
    refused(result, f"{strip}: buffers[0].uri 'walk.bin' ")
    # "cannot be read" where the folder's file system forbids devices (nodev)
    assert "is a character device" in result.stderr or "cannot be read" in result.stderr


# -- textures in formats glTF does not allow ------------------------------------------------------


def _encoded(kind: str) -> bytes:
    out = io.BytesIO()
    Image.fromarray(CHECKER).save(out, kind)
    return out.getvalue()


FAKE_GS = """#!/bin/sh
echo "$@" >> "{log}"
exit 1
"""


@pytest.mark.parametrize("placement", ["file", "embedded"])
@pytest.mark.parametrize("kind, start", [("EPS", b"%!PS-Ado"), ("TIFF", b"II*\x00"), ("BMP", b"BM")])
def test_a_texture_in_another_format_is_refused_without_running_anything(tmp_path, kind, start, placement):
    data = _encoded(kind)
    assert data.startswith(start)
    doc, blob = textured_quad([(data, "image/png")], {"source": 0}, [], [])
    if placement == "file":
        doc["images"] = [{"uri": "skin.png"}]
        (tmp_path / "skin.png").write_bytes(data)
    model = builders.save_dict(doc, blob, tmp_path, "quad", "glb")
    tools = tmp_path / "bin"
    tools.mkdir()
    log = tmp_path / "gs.log"
    (tools / "gs").write_text(FAKE_GS.format(log=log))
    (tools / "gs").chmod(0o755)
    result = skinrender_cli("info", model, path=f"{tools}{os.pathsep}{os.environ.get('PATH', '')}")
    assert not log.exists(), f"gs ran: {log.read_text()}"
    refused(result, f"{model}: images[0]: is not a PNG or JPEG image (it starts with {data[:8]!r})")


def test_a_webp_image_is_read_only_through_ext_texture_webp(tmp_path):
    webp = _encoded("WEBP")
    doc, blob = textured_quad([(webp, "image/webp")], {"source": 0}, [], [])
    model = builders.save_dict(doc, blob, tmp_path, "quad", "glb")
    refused(skinrender_cli("info", model), "images[0]: is not a PNG or JPEG image (it starts with b'RIFF")


# -- a texture larger than Pillow's own bomb limit ------------------------------------------------


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def _header_only_png(width: int, height: int) -> bytes:
    """A PNG that declares ``width`` x ``height`` RGB pixels and holds the first 100 bytes of one row."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", zlib.compress(bytes(100))) + _chunk(b"IEND", b"")
    )


BIG = (15_000, 12_000)  # 180 M pixels: above twice Pillow's MAX_IMAGE_PIXELS, below max_texture_pixels


@pytest.fixture
def big_texture(tmp_path) -> Path:
    assert BIG[0] * BIG[1] > 2 * Image.MAX_IMAGE_PIXELS
    doc, blob = textured_quad([(_header_only_png(*BIG), "image/png")], {"source": 0}, [], [])
    return builders.save_dict(doc, blob, tmp_path, "big", "glb")


def test_a_texture_above_the_limit_is_refused_by_name_before_decoding(big_texture):
    result = skinrender_cli("info", big_texture, "--limit", "max_texture_pixels=100000000")
    refused(
        result,
        "images[0]: 180,000,000 pixels is more than the limit max_texture_pixels=100,000,000",
        "--limit max_texture_pixels=N",
    )


def test_a_raised_limit_is_not_overruled_by_pillows_bomb_check(big_texture):
    result = skinrender_cli("info", big_texture, "--limit", "max_texture_pixels=200000000")
    # the header passes both limits; what fails is decoding the missing rows, not Pillow's bomb check
    refused(result, "images[0]: cannot decode the image (OSError: image file is truncated")
    assert "exceeds limit" not in result.stderr and "unknown error" not in result.stderr


def test_the_bomb_check_is_restored_after_a_decode(tmp_path):
    from skinrender.gltf import load_asset

    doc, blob = textured_quad([(png(CHECKER), "image/png")], {"source": 0}, [], [])
    before = Image.MAX_IMAGE_PIXELS
    asset = load_asset(builders.save_dict(doc, blob, tmp_path, "quad", "glb"))
    np.testing.assert_array_equal(asset.images[0].pixels[..., :3], CHECKER)
    assert before == Image.MAX_IMAGE_PIXELS


def test_diff_reads_only_png(tmp_path):
    (tmp_path / "a.png").write_bytes(png(CHECKER))
    (tmp_path / "b.png").write_bytes(_encoded("BMP"))
    refused(skinrender_cli("diff", tmp_path / "a.png", tmp_path / "b.png"), "b.png: not a readable image (is not a PNG")
