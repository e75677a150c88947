"""Environment maps from files (.hdr RGBE, .exr) and the Lighting setting: decoding and clear errors."""

from __future__ import annotations

import os
import re
import struct
import subprocess
import sys
import tracemalloc

import numpy as np
import OpenEXR
import pytest

from skinrender.errors import EnvironmentFileError, InputError, OptionError
from skinrender.renderer import environment
from skinrender.renderer.environment import read_environment
from skinrender.renderer.lighting import Lighting


def to_rgbe(rgb: np.ndarray) -> np.ndarray:
    """(H, W, 4) uint8 RGBE of linear RGB, as Ward's float2rgbe: mantissas on a shared exponent."""
    brightest = rgb.max(axis=-1)
    mantissa, exponent = np.frexp(brightest)
    scale = np.where(brightest > 1e-32, mantissa * 256.0 / np.maximum(brightest, 1e-32), 0.0)
    out = np.zeros(rgb.shape[:2] + (4,), np.uint8)
    out[..., :3] = np.floor(rgb * scale[..., None])
    out[..., 3] = np.where(brightest > 1e-32, exponent + 128, 0)
    return out


def rle_channel(values: np.ndarray) -> bytes:
    """One channel of a scanline in Radiance's new RLE: runs of 3+ equal bytes, literals otherwise."""
    out, i, n = bytearray(), 0, len(values)
    while i < n:
        run = 1
        while i + run < n and run < 127 and values[i + run] == values[i]:
            run += 1
        if run >= 3:
            out += bytes([128 + run, values[i]])
            i += run
            continue
        start = i
        while i < n and i - start < 128 and not (i + 2 < n and values[i] == values[i + 1] == values[i + 2]):
            i += 1
        out += bytes([i - start]) + bytes(values[start:i])
    return bytes(out)


def write_hdr(path, rgb: np.ndarray, rle: bool, header: bytes = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n") -> None:
    height, width = rgb.shape[:2]
    pixels = to_rgbe(rgb)
    body = bytearray()
    for row in pixels:
        if rle:
            body += bytes([2, 2, width >> 8, width & 255])
            for channel in range(4):
                body += rle_channel(row[:, channel])
        else:
            body += row.tobytes()
    path.write_bytes(header + f"-Y {height} +X {width}\n".encode() + bytes(body))


def panorama(height: int = 16) -> np.ndarray:
    """A 2:1 map with flat regions (long runs) and noise (literals), values from 1e-3 to 40."""
    rng = np.random.default_rng(5)
    rgb = np.full((height, 2 * height, 3), 0.25)
    rgb[: height // 2] = rng.uniform(1e-3, 40.0, size=(height // 2, 2 * height, 3))
    rgb[-2:, :5] = (2.0, 0.5, 0.125)
    return rgb


@pytest.mark.parametrize("rle", [True, False], ids=["rle", "flat"])
def test_rgbe_files_decode_to_their_radiance_within_the_shared_exponent_precision(tmp_path, rle):
    rgb = panorama()
    write_hdr(tmp_path / "studio.hdr", rgb, rle=rle)
    decoded = read_environment(tmp_path / "studio.hdr")
    assert decoded.shape == rgb.shape and decoded.dtype == np.float32
    # An 8-bit mantissa on the brightest channel's exponent: error below 1/128 of that channel.
    bound = np.broadcast_to(rgb.max(axis=-1, keepdims=True) / 128.0 + 1e-9, rgb.shape)
    np.testing.assert_array_less(np.abs(decoded - rgb), bound)
    np.testing.assert_array_equal(decoded[-1, 0], [2.0, 0.5, 0.125])  # powers of two are exact


def test_exr_files_read_their_rgb_channels_whatever_the_pixel_types(tmp_path):
    rgb = panorama().astype(np.float32)
    r, g, b = (np.ascontiguousarray(rgb[..., c]) for c in range(3))  # OpenEXR reads buffers in C order
    channels = {"R": r, "G": g.astype(np.float16), "B": b, "A": np.ones(rgb.shape[:2], np.float32)}
    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}, channels).write(
        str(tmp_path / "e.exr")
    )
    decoded = read_environment(tmp_path / "e.exr")
    np.testing.assert_array_equal(decoded[..., 0], rgb[..., 0])
    np.testing.assert_array_equal(decoded[..., 1], rgb[..., 1].astype(np.float16).astype(np.float32))


def write_exr(path, rgb: np.ndarray) -> None:
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, {"RGB": np.ascontiguousarray(rgb, np.float32)}).write(str(path))


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: None, r"missing\.hdr: environment file not found"),
        (lambda p: p.write_bytes(b"PK\x03\x04 not an image"), r"not a Radiance HDR file \(first bytes b'PK"),
        (
            lambda p: write_hdr(p, np.ones((16, 16, 3)), rle=True),
            r"16x16 is not an equirectangular panorama; it must be twice as wide",
        ),
        (
            lambda p: p.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_xyze\n\n-Y 2 +X 4\n"),
            r"pixel format '32-bit_rle_xyze'",
        ),
        (lambda p: p.write_bytes(b"#?RADIANCE\n\n+X 4 -Y 2\n"), r"resolution line b'\+X 4 -Y 2' not understood"),
        (lambda p: p.write_bytes(b"#?RADIANCE\n\n-Y 2 +X 4\n" + bytes(20)), r"truncated: scanline 1 of 2"),
        (
            lambda p: p.write_bytes(b"#?RADIANCE\n\n-Y 1 +X 16\n" + bytes([2, 2, 0, 16, 200, 1])),
            r"corrupt run-length data in scanline 0",
        ),
        (
            lambda p: p.write_bytes(b"#?RADIANCE\n\n-Y 1 +X 16\n" + bytes([2, 2, 0, 16, 130, 1])),
            r"truncated: run-length scanline 0",
        ),
    ],
    ids=["not-found", "not-an-image", "not-2-to-1", "xyze", "rotated", "truncated", "bad-run", "short-rle"],
)
def test_bad_hdr_files_are_clear_input_errors(tmp_path, make, message):
    path = tmp_path / ("missing.hdr" if "missing" in message else "bad.hdr")
    make(path)
    with pytest.raises(EnvironmentFileError, match=message) as raised:
        read_environment(path)
    assert isinstance(raised.value, InputError) and raised.value.exit_code == 2
    assert str(path) in str(raised.value)


def test_bad_exr_files_and_unknown_formats_are_clear_input_errors(tmp_path):
    (tmp_path / "junk.exr").write_bytes(b"hello")
    with pytest.raises(EnvironmentFileError, match=r"junk\.exr: not a readable OpenEXR image"):
        read_environment(tmp_path / "junk.exr")
    OpenEXR.File({"type": OpenEXR.scanlineimage}, {"Y": np.ones((4, 8), np.float32)}).write(str(tmp_path / "grey.exr"))
    with pytest.raises(EnvironmentFileError, match=r"EXR has no R, G, B channel \(channels: Y\)"):
        read_environment(tmp_path / "grey.exr")
    nan = np.ones((4, 8, 3), np.float32)
    nan[1, 2, 0] = np.nan
    write_exr(tmp_path / "nan.exr", nan)
    with pytest.raises(EnvironmentFileError, match=r"holds NaN or infinite values"):
        read_environment(tmp_path / "nan.exr")
    (tmp_path / "photo.png").write_bytes(b"\x89PNG")
    with pytest.raises(
        EnvironmentFileError, match=r"unknown environment format '\.png'; use an equirectangular \.hdr or \.exr"
    ):
        read_environment(tmp_path / "photo.png")
    with pytest.raises(EnvironmentFileError, match=r"is a folder, not a regular file"):
        read_environment(tmp_path)


def test_negative_exr_values_are_clipped_to_black(tmp_path):
    rgb = np.full((4, 8, 3), -0.5, np.float32)
    write_exr(tmp_path / "neg.exr", rgb)
    np.testing.assert_array_equal(read_environment(tmp_path / "neg.exr"), 0.0)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"rotation": float("nan")}, r"environment_rotation=nan: must be a finite number"),
        ({"intensity": -1.0}, r"environment_intensity=-1.0: must be between 0 and 10000"),
        ({"intensity": float("inf")}, r"environment_intensity=inf: must be a finite number"),
        ({"intensity": True}, r"environment_intensity: expected a number"),
        ({"environment": ""}, r"environment='': expected a non-empty string"),
    ],
)
def test_bad_lighting_settings_are_the_option_rows_errors(fields, message):
    with pytest.raises(OptionError, match=message):
        Lighting(**fields)


# --- hostile files: sizes from the header, special files, values too large --------------------------


def peak_bytes(read) -> int:
    """The most memory Python and numpy held while ``read()`` ran (it must raise)."""
    tracemalloc.start()
    try:
        with pytest.raises(EnvironmentFileError) as raised:
            read()
        return tracemalloc.get_traced_memory()[1], str(raised.value)
    finally:
        tracemalloc.stop()


def test_an_rgbe_header_declaring_a_huge_map_is_refused_before_the_pixels_are_read(tmp_path):
    path = tmp_path / "huge.hdr"
    path.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 50000 +X 100000\n")
    os.truncate(path, 2**31)  # 2 GB of (sparse) pixel data after the header
    peak, message = peak_bytes(lambda: read_environment(path))
    assert "100000x50000 is more than the 16384x8192 pixels of the largest environment read" in message
    assert peak < 16 * 1024**2


def test_an_exr_header_declaring_a_huge_data_window_is_refused_before_decoding(tmp_path):
    small = tmp_path / "small.exr"
    write_exr(small, np.ones((2, 4, 3), np.float32))
    data = bytearray(small.read_bytes())
    key = b"dataWindow\x00box2i\x00" + struct.pack("<i", 16)
    at = data.index(key) + len(key)
    data[at : at + 16] = struct.pack("<4i", 0, 0, 99_999, 49_999)  # xmin, ymin, xmax, ymax
    (tmp_path / "huge.exr").write_bytes(bytes(data))
    peak, message = peak_bytes(lambda: read_environment(tmp_path / "huge.exr"))
    assert "100000x50000 is more than the 16384x8192 pixels" in message
    assert peak < 16 * 1024**2


def test_exr_parts_and_channels_beyond_rgb_count_towards_the_decoded_size(tmp_path, monkeypatch):
    channels = {"RGB": np.ones((4, 8, 3), np.float32)} | {f"AOV{i}": np.ones((4, 8), np.float32) for i in range(10)}
    OpenEXR.File({"type": OpenEXR.scanlineimage}, channels).write(str(tmp_path / "aovs.exr"))
    decoded = 4 * 8 * 13 * 4  # 13 channels of 4-byte samples
    monkeypatch.setattr(environment, "MAX_EXR_BYTES", decoded)
    assert read_environment(tmp_path / "aovs.exr").shape == (4, 8, 3)
    monkeypatch.setattr(environment, "MAX_EXR_BYTES", decoded - 1)
    with pytest.raises(
        EnvironmentFileError, match=rf"1 part\(s\) and 13 channel\(s\) would decode to {decoded:,} bytes"
    ):
        read_environment(tmp_path / "aovs.exr")


def test_radiance_too_large_to_filter_is_refused(tmp_path):
    rgb = np.ones((4, 8, 3), np.float32)
    rgb[1, 2] = 3e38  # finite in float32, but sums and scaling of it overflow
    write_exr(tmp_path / "sun.exr", rgb)
    with pytest.raises(EnvironmentFileError, match=r"sun\.exr: holds values up to 3e\+38, too large to filter"):
        read_environment(tmp_path / "sun.exr")


@pytest.mark.parametrize("kind", ["fifo", "device", "link-to-device"])
def test_a_special_file_as_environment_exits_2_without_blocking(tmp_path, kind):
    path = tmp_path / "env.hdr"
    if kind == "fifo":
        os.mkfifo(path)  # open() would wait for a writer for ever
    elif kind == "device":
        path = "/dev/zero"  # endless
    else:
        path.symlink_to("/dev/zero")
    what = "a FIFO (named pipe)" if kind == "fifo" else "a character device"
    with pytest.raises(EnvironmentFileError, match=rf"^{path}: is {re.escape(what)}, not a regular file"):
        read_environment(path)
    args = ["render", "--environment", str(path), "--frames", "1", "--size", "16x16", "--out", str(tmp_path / "f/")]
    result = subprocess.run(
        [sys.executable, "-m", "skinrender", *args], capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert result.returncode == 2, result.stderr
    # The run names the file it read: a link's target (the environment's cache key is its real path).
    assert f"error: {os.path.realpath(path)}: is {what}, not a regular file" in result.stderr
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "f").exists()
