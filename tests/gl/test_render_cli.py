"""The render command end to end, in-process through skinrender.cli.main, on software GL."""

from __future__ import annotations

import json
import os
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import OpenEXR
import pytest

from skinrender.cli import main
from skinrender.renderer.film import tonemap
from tests.fixtures import builders
from tests.fixtures.media import video_frames

pytestmark = pytest.mark.gl

MODELS = Path(__file__).resolve().parents[2].parent / "shared" / "models"
SMALL = ["--size", "64x48", "--msaa", "0", "--quiet"]


def render(*argv: str) -> int:
    return main(["--anim", "rumba", *SMALL, *argv])


def srgb_to_linear(levels: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 decoding of 0-255 levels (float, fractional levels allowed) to linear 0-1."""
    c = np.asarray(levels, np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def read_png(path: Path) -> np.ndarray:
    return iio.imread(path, plugin="pillow")


def decode_video(path: Path, width: int, height: int) -> np.ndarray:
    """(N, height, width, 3) uint8: every stored frame as ffmpeg decodes it, after checking the size."""
    frames = video_frames(path)
    assert frames.shape[1:3] == (height, width)
    return frames


def files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_a_folder_gets_numbered_frames(gl_ctx, tmp_path):
    assert render("--frames", "3", "--out", f"{tmp_path}/") == 0
    assert files(tmp_path) == ["frame_0000.png", "frame_0001.png", "frame_0002.png"]
    for name in files(tmp_path):
        image = read_png(tmp_path / name)
        assert image.shape == (48, 64, 3) and image.dtype == np.uint8  # opaque background: no alpha channel


@pytest.mark.parametrize(
    ("pattern", "expected"),
    [
        ("%04d.png", ["0000.png", "0001.png", "0002.png"]),
        ("shot_####.png", ["shot_0000.png", "shot_0001.png", "shot_0002.png"]),
        ("f%d.png", ["f0.png", "f1.png", "f2.png"]),
    ],
)
def test_frame_name_patterns(gl_ctx, tmp_path, pattern, expected):
    assert render("--frames", "3", "--out", str(tmp_path / pattern)) == 0
    assert files(tmp_path) == expected


def test_first_number_shifts_only_the_file_names(gl_ctx, tmp_path):
    frames = ["--frames", "3", "--shade", "unlit", "--size", "64x64"]
    assert render(*frames, "--first-number", "1001", "--out", str(tmp_path / "shot" / "####.png")) == 0
    assert render(*frames, "--out", str(tmp_path / "plain" / "####.png")) == 0
    assert files(tmp_path / "shot") == ["1001.png", "1002.png", "1003.png"]
    for i in range(3):  # frame i of the render, whatever its number
        shifted, plain = read_png(tmp_path / "shot" / f"{1001 + i}.png"), read_png(tmp_path / "plain" / f"{i:04d}.png")
        assert shifted.shape == (64, 64, 3)
        np.testing.assert_array_equal(shifted, plain)
    assert not np.array_equal(read_png(tmp_path / "shot" / "1001.png"), read_png(tmp_path / "shot" / "1002.png"))


def test_the_summary_names_the_files_written(gl_ctx, tmp_path, capsys):
    # Many frames to out.png become out_0000.png, ...: the closing line says so, not "out.png".
    assert (
        main(["--anim", "rumba", "--size", "64x48", "--msaa", "0", "--frames", "2", "--out", str(tmp_path / "out.png")])
        == 0
    )
    assert files(tmp_path) == ["out_0000.png", "out_0001.png"]
    assert capsys.readouterr().err.rstrip().endswith(f"-> {tmp_path / 'out_%04d.png'}")


def test_the_same_command_twice_gives_byte_identical_pngs(gl_ctx, tmp_path):
    for run in ("a", "b"):
        assert render("--frames", "3", "--start", "0.4", "--out", f"{tmp_path / run}/") == 0
    names = files(tmp_path / "a")
    assert names == files(tmp_path / "b") and len(names) == 3
    for name in names:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    assert (tmp_path / "a" / names[0]).read_bytes() != (tmp_path / "a" / names[2]).read_bytes()  # she dances


@pytest.mark.parametrize("precision", ["--exr-half", "--exr-float"])
def test_exr_frames_are_the_linear_version_of_the_png_frames(gl_ctx, tmp_path, precision):
    assert render("--frames", "2", "--out", f"{tmp_path / 'png'}/") == 0
    assert render("--frames", "2", precision, "--out", str(tmp_path / "exr" / "%04d.exr")) == 0
    assert files(tmp_path / "exr") == ["0000.exr", "0001.exr"]
    for index in range(2):
        with OpenEXR.File(str(tmp_path / "exr" / f"{index:04d}.exr")) as exr:
            rgba = np.asarray(exr.channels()["RGBA"].pixels, np.float64)
        assert rgba.shape == (48, 64, 4)
        levels = read_png(tmp_path / "png" / f"frame_{index:04d}.png").astype(np.float64)
        assert len(np.unique(levels)) > 20  # lit: many tones, so the comparison means something
        # EXR keeps the scene's linear light; the PNG shows it through the default display curve
        # (Khronos PBR Neutral). The background is the user's colour in both, never tone mapped.
        rgb = rgba[..., :3]
        is_background = np.isclose(rgb, srgb_to_linear(np.full(3, 0x30)), rtol=2e-3).all(axis=-1)
        assert is_background.any() and (~is_background).sum() > 200
        display = np.where(is_background[..., None], rgb, tonemap(rgb, "neutral"))
        # Within 8-bit quantisation: the linear value lies within one level of the PNG's (the PNG
        # is encoded on the GPU from a half-float target, so rounding may land on either side).
        low, high = srgb_to_linear(np.maximum(levels - 1, 0)), srgb_to_linear(levels + 1)
        assert ((display >= low) & (display <= high)).all()
        np.testing.assert_array_equal(rgba[..., 3], 1.0)


@pytest.mark.parametrize("suffix", ["mp4", "webm", "gif", "mov"])
def test_videos_decode_to_the_requested_frames_and_size(gl_ctx, tmp_path, suffix):
    path = tmp_path / f"clip.{suffix}"
    assert render("--frames", "5", "--fps", "10", "--out", str(path)) == 0
    frames = decode_video(path, 64, 48)
    assert frames.shape == (5, 48, 64, 3)
    assert frames.reshape(5, -1).std(axis=1).min() > 5  # pictures, not blank frames


def clip_of_length(folder: Path, seconds: float) -> Path:
    """two_bone_strip with its "bend" keys moved to t = 0 and ``seconds``."""
    gltf = builders.two_bone_strip()
    times = gltf.accessors[gltf.animations[0].samplers[0].input]
    view = gltf.bufferViews[times.bufferView]
    blob = bytearray(gltf.binary_blob())
    blob[view.byteOffset : view.byteOffset + 8] = np.float32([0.0, seconds]).tobytes()
    times.max = [seconds]
    return builders.save_dict(builders.as_dict(gltf), bytes(blob), folder, "short", "glb")


def test_one_loop_at_24_fps_of_a_0708_s_clip_is_17_frames(gl_ctx, tmp_path):
    # round(1 * 0.708 * 24) = round(16.99) = 17 (DESIGN §3)
    model = clip_of_length(tmp_path, 0.708)
    out = tmp_path / "frames"
    assert main([str(model), "--anim", "bend", "--loops", "1", "--fps", "24", *SMALL, "--out", f"{out}/"]) == 0
    assert files(out) == [f"frame_{i:04d}.png" for i in range(17)]


@pytest.mark.models
@pytest.mark.skipif(not (MODELS / "Fox.glb").is_file(), reason=f"no {MODELS / 'Fox.glb'}")
def test_one_loop_of_the_fox_walk_at_24_fps_is_17_frames(gl_ctx, tmp_path):
    assert (
        main(
            [str(MODELS / "Fox.glb"), "--anim", "Walk", "--loops", "1", "--fps", "24", *SMALL, "--out", f"{tmp_path}/"]
        )
        == 0
    )
    assert len(files(tmp_path)) == 17


def test_report_has_frames_stages_and_gl_renderer(gl_ctx, tmp_path):
    report = tmp_path / "run.json"
    assert render("--frames", "3", "--out", f"{tmp_path / 'f'}/", "--report", str(report)) == 0
    data = json.loads(report.read_text())
    assert data["frames"] == 3 and data["skipped"] == 0
    assert data["gl"]["GL_RENDERER"] == gl_ctx.info["GL_RENDERER"]
    assert {"sample", "render", "readback", "encode"} <= set(data["stages"])
    assert all(v >= 0 for v in data["stages"].values())


@pytest.mark.parametrize("shade", ["weights", "joints"])
def test_weights_and_joints_views_are_coloured(gl_ctx, tmp_path, shade):
    assert render("--frames", "1", "--shade", shade, "--size", "96x96", "--out", f"{tmp_path}/") == 0
    rgb = read_png(tmp_path / "frame_0000.png").astype(int)
    saturated = (rgb.max(axis=2) - rgb.min(axis=2)) > 60  # the grey background has none
    assert saturated.sum() > 200
    hues = {tuple(c // 32) for c in rgb[saturated]}
    assert len(hues) >= 3  # several weights or joints, not one flat colour


def test_transparent_background_writes_straight_alpha(gl_ctx, tmp_path):
    args = ["--frames", "1", "--msaa", "4", "--shade", "unlit"]
    assert render(*args, "--background", "transparent", "--out", f"{tmp_path / 't'}/") == 0
    assert render(*args, "--background", "#000000", "--out", f"{tmp_path / 'k'}/") == 0
    clear = read_png(tmp_path / "t" / "frame_0000.png").astype(np.float64)
    black = read_png(tmp_path / "k" / "frame_0000.png").astype(np.float64)
    assert clear.shape == (48, 64, 4) and black.shape == (48, 64, 3)
    alpha = clear[..., 3] / 255
    assert alpha[0, 0] == 0 and (alpha == 0).sum() > 0.5 * alpha.size  # nothing outside the model
    assert (alpha == 1).sum() > 50
    edges = (alpha > 0.2) & (alpha < 0.8)
    assert edges.sum() > 10  # MSAA gives partly covered pixels
    # Straight alpha: colour times alpha, composited in linear light, is the render over black.
    over_black = srgb_to_linear(clear[..., :3]) * alpha[..., None]
    np.testing.assert_allclose(over_black[edges], srgb_to_linear(black[..., :3])[edges], atol=0.02)
    np.testing.assert_array_equal(clear[alpha == 1][:, :3], black[alpha == 1])


def snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    return {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in sorted(folder.iterdir())}


def test_existing_output_is_refused_and_left_untouched(gl_ctx, tmp_path, capsys):
    assert render("--frames", "2", "--out", f"{tmp_path}/") == 0
    before = snapshot(tmp_path)
    capsys.readouterr()
    assert render("--frames", "2", "--start", "1", "--out", f"{tmp_path}/") == 2
    assert "--overwrite" in capsys.readouterr().err
    assert snapshot(tmp_path) == before


def test_existing_video_is_refused(gl_ctx, tmp_path):
    path = tmp_path / "clip.mp4"
    path.write_bytes(b"not a video")
    assert render("--frames", "2", "--out", str(path)) == 2
    assert path.read_bytes() == b"not a video"


def test_overwrite_replaces_every_frame(gl_ctx, tmp_path):
    assert render("--frames", "2", "--out", f"{tmp_path}/") == 0
    (tmp_path / "frame_0000.png").write_bytes(b"junk")
    assert render("--frames", "2", "--overwrite", "--out", f"{tmp_path}/") == 0
    assert files(tmp_path) == ["frame_0000.png", "frame_0001.png"]
    assert read_png(tmp_path / "frame_0000.png").shape == (48, 64, 3)


def test_skip_existing_renders_only_the_missing_frames(gl_ctx, tmp_path):
    assert render("--frames", "3", "--out", f"{tmp_path}/") == 0
    kept = tmp_path / "frame_0000.png"
    stand_in = iio.imwrite("<bytes>", np.zeros((2, 2, 3), np.uint8), extension=".png")
    kept.write_bytes(stand_in)  # a whole PNG (not this render's frame) that must not be re-rendered
    os.unlink(tmp_path / "frame_0002.png")
    report = tmp_path.parent / f"{tmp_path.name}-report.json"
    assert render("--frames", "3", "--skip-existing", "--report", str(report), "--out", f"{tmp_path}/") == 0
    assert kept.read_bytes() == stand_in
    assert files(tmp_path) == ["frame_0000.png", "frame_0001.png", "frame_0002.png"]
    assert read_png(tmp_path / "frame_0002.png").shape == (48, 64, 3)
    data = json.loads(report.read_text())
    assert (data["frames"], data["skipped"]) == (1, 2)


def test_turntable_changes_the_view_every_frame(gl_ctx, tmp_path):
    # matrix_chain has no animation: every frame is the same pose, so only the camera can differ.
    model = str(builders.save(builders.matrix_chain(), tmp_path, "chain"))
    args = [model, *SMALL, "--frames", "3", "--shade", "mask", "--background", "transparent"]
    assert main([*args, "--out", f"{tmp_path / 'still'}/"]) == 0
    assert main([*args, "--turntable", "--out", f"{tmp_path / 'turn'}/"]) == 0
    still = [read_png(p) for p in sorted((tmp_path / "still").iterdir())]
    turn = [read_png(p) for p in sorted((tmp_path / "turn").iterdir())]
    assert all(np.array_equal(still[0], s) for s in still)
    np.testing.assert_array_equal(turn[0], still[0])  # the turn starts at the still camera
    assert not np.array_equal(turn[0], turn[1]) and not np.array_equal(turn[1], turn[2])


def test_info_gl_prints_the_gl_renderer(gl_ctx, capsys):
    assert main(["info", "--gl"]) == 0
    out = capsys.readouterr().out
    assert f"GL_RENDERER: {gl_ctx.info['GL_RENDERER']}" in out
    assert "hip-hop" in out


def read_exr_rgba(path: Path) -> np.ndarray:
    with OpenEXR.File(str(path)) as exr:
        return np.asarray(exr.channels()["RGBA"].pixels, np.float64)


def test_environment_options_light_the_model(gl_ctx, tmp_path, monkeypatch):
    # Uniform environments: black (the key light alone) and pure green.
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    black = np.zeros((16, 32, 3), np.float32)
    OpenEXR.File(header, {"RGB": black}).write(str(tmp_path / "black.exr"))
    OpenEXR.File(header, {"RGB": black + np.float32([0, 1, 0])}).write(str(tmp_path / "green.exr"))
    monkeypatch.chdir(tmp_path)  # a relative --environment is relative to the current folder

    def frame(name: str, *options: str) -> np.ndarray:
        assert render("--frames", "1", "--background", "transparent", *options, "--out", f"out/{name}.exr") == 0
        return read_exr_rgba(tmp_path / "out" / f"{name}.exr")

    key_only = frame("black", "--environment", "black.exr")
    lit, studio = frame("green", "--environment", "green.exr"), frame("studio")
    covered = lit[..., 3] == 1.0
    assert covered.sum() > 200
    # EXR is linear by default (no tone curve), so the green environment adds green light only.
    added = lit[covered, :3] - key_only[covered, :3]
    assert (added[:, 1] > 0.01).mean() > 0.95
    np.testing.assert_allclose(added[:, [0, 2]], 0.0, atol=2e-3)
    assert np.abs(studio[covered, 0] - key_only[covered, 0]).max() > 0.05  # the default studio does light it
    # Exposure is an exact factor (within half-float rounding); the intensity scales the environment only.
    brighter = frame("brighter", "--environment", "green.exr", "--exposure", "1")
    np.testing.assert_allclose(brighter[covered, :3], 2 * lit[covered, :3], rtol=2e-3, atol=1e-4)
    doubled = frame("doubled", "--environment", "green.exr", "--environment-intensity", "2")
    np.testing.assert_allclose(doubled[covered, :3] - key_only[covered, :3], 2 * added, rtol=5e-3, atol=2e-3)
    # An explicit curve applies to EXR too: neutral maps into [0, 1] and changes the linear values.
    curved = frame("curved", "--environment", "green.exr", "--exposure", "1", "--tonemap", "neutral")
    assert curved[covered, :3].max() <= 1.0 + 1e-3 and not np.allclose(curved[covered, :3], brighter[covered, :3])
