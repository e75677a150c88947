"""A turntable's gallery tile and sheet thumbnail show the model's front, rendered for real.

The model is a grey box with a red panel on its +Z face (its front: no skin, so ``--front auto``
keeps +Z): the panel is seen only from the front half of the orbit, most of it head-on. The tile
must be the frame that shows the most red, and that frame is the one the turntable's azimuth puts
at the front; the middle frame, which galleries showed before, sees the back and no red at all.
``skinrender sheet`` of the files alone finds that frame where the output records it.
"""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pygltflib as g
import pytest

from fixtures.builders import Builder, save
from fixtures.media import video_frames
from skinrender.batch import run_batch
from skinrender.camera import facing_frame
from skinrender.cli import main
from skinrender.golden import load_image
from skinrender.job import CameraSpec
from skinrender.review import sheet_command

pytestmark = pytest.mark.gl

FRAMES = 12  # one turn from azimuth 30: frame i is at 30 + 30 i degrees, frame 11 at 360, the front


def _box(b: Builder, lo: tuple[float, float, float], hi: tuple[float, float, float], material: int) -> g.Primitive:
    """An axis-aligned box, faces wound counter-clockwise seen from outside."""
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], np.float32)
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]  # -x +x -y +y -z +z
    indices = np.array([[a, b_, c, a, c, d] for a, b_, c, d in faces], np.uint16).reshape(-1)
    return g.Primitive(
        attributes=g.Attributes(POSITION=b.accessor(corners, "VEC3", minmax=True)),
        indices=b.accessor(indices, "SCALAR", ctype=5123),
        material=material,
    )


def front_marked_box() -> g.GLTF2:
    b = Builder()
    b.gltf.materials = [
        g.Material(pbrMetallicRoughness=g.PbrMetallicRoughness(baseColorFactor=[0.5, 0.5, 0.5, 1.0])),
        g.Material(pbrMetallicRoughness=g.PbrMetallicRoughness(baseColorFactor=[1.0, 0.0, 0.0, 1.0])),
    ]
    body = _box(b, (-0.5, 0.0, -0.3), (0.5, 2.0, 0.3), 0)
    panel = _box(b, (-0.3, 0.8, 0.3), (0.3, 1.6, 0.35), 1)  # on the +Z face
    b.gltf.meshes = [g.Mesh(name="marked", primitives=[body, panel])]
    b.gltf.nodes = [g.Node(name="box", mesh=0)]
    b.gltf.scenes = [g.Scene(nodes=[0])]
    return b.finish()


def _red(image: np.ndarray) -> int:
    rgb = image[..., :3].astype(np.int16)
    return int(((rgb[..., 0] > 150) & (rgb[..., 1] < 80) & (rgb[..., 2] < 80)).sum())


def test_a_turntable_gallery_tile_shows_the_front(gl_ctx, tmp_path: Path):
    save(front_marked_box(), tmp_path, "box")
    (tmp_path / "m.toml").write_text(
        f'[defaults]\nsize = "64x64"\nmsaa = 0\nshade = "unlit"\nframes = {FRAMES}\nturntable = true\n\n'
        '[[job]]\nmodel = "box.glb"\nout = "spin/"\n'
    )
    report = run_batch(str(tmp_path / "m.toml"), workers=1, gallery=str(tmp_path / "review"))
    assert report.outcomes[0].error is None
    frames = [iio.imread(tmp_path / "spin" / f"frame_{k:04d}.png") for k in range(FRAMES)]
    reds = [_red(frame) for frame in frames]
    assert int(np.argmax(reds)) == FRAMES - 1 and reds[FRAMES // 2] == 0  # the front head-on; the back
    # 64x64 frames in 256x144 boxes: scale 2.25, so tile pixel i shows frame pixel floor(i * 64 / 144)
    nearest = np.arange(144) * 64 // 144
    tile = iio.imread(tmp_path / "review" / "thumbs" / "0000.png")
    np.testing.assert_array_equal(tile, frames[FRAMES - 1][..., :3][nearest][:, nearest])
    assert 'class="note"' not in (tmp_path / "review" / "index.html").read_text()  # a covered frame


# -- skinrender sheet of the files alone ----------------------------------------------------------


def _render(tmp_path: Path, out: str, *options: str) -> None:
    """The box rendered as a 64x64 unlit turntable of FRAMES frames (unless ``options`` say otherwise) to ``out``."""
    if not (tmp_path / "box.glb").exists():
        save(front_marked_box(), tmp_path, "box")
    argv = [str(tmp_path / "box.glb"), "--size", "64x64", "--msaa", "0", "--shade", "unlit", "--quiet"]
    assert main([*argv, "--frames", str(FRAMES), *options, "--out", str(tmp_path / out)]) == 0


def _frames_of(path: Path) -> list[np.ndarray]:
    """Every frame of an output, (H, W, 3) uint8, decoded here: a video by ffmpeg, image files by name order."""
    if path.is_file():
        return list(video_frames(path))
    return [load_image(file)[..., :3] for file in sorted(path.iterdir())]


def _sheet_tile(tmp_path: Path, output: Path, **options) -> np.ndarray:
    page = sheet_command([output], tmp_path / f"review_{output.name}", overwrite=True, **options)
    assert 'class="note"' not in page.read_text()
    return load_image(page.parent / "thumbs" / "0000.png")


def _shown(tile: np.ndarray, frames: list[np.ndarray]) -> int:
    """The frame a 144x144 tile of 64x64 frames shows: the nearest in pixels (a video's decode is its own)."""
    nearest = np.arange(144) * 64 // 144
    errors = [np.abs(tile.astype(np.int16) - frame[nearest][:, nearest]).mean() for frame in frames]
    assert min(errors) < 2.0
    return int(np.argmin(errors))


@pytest.mark.parametrize("out", ["spin/", "film/", "spin.mp4", "exr/####.exr"])
def test_the_sheet_of_a_turntable_shows_its_front(gl_ctx, tmp_path: Path, out: str):
    _render(tmp_path, out, "--turntable", *(["--first-number", "1001"] if out == "film/" else []))
    output = tmp_path / out.split("/")[0]
    frames = _frames_of(output)
    reds = [_red(frame) for frame in frames]
    front = facing_frame(CameraSpec(turntable=True), range(FRAMES), FRAMES, 1 / 30)
    assert front == FRAMES - 1 and int(np.argmax(reds)) == front and reds[0] < reds[front]
    assert _shown(_sheet_tile(tmp_path, output), frames) == front  # the sheet used to show frame 0
    assert _shown(_sheet_tile(tmp_path, output, thumbnail_time=0.1), frames) == 3  # a time still chooses


def test_every_chunk_of_a_sequence_records_the_same_front(gl_ctx, tmp_path: Path):
    _render(tmp_path, "spin/", "--turntable", "--frame-range", "0-5")  # a farm's chunks, one folder
    _render(tmp_path, "spin/", "--turntable", "--frame-range", "6-11")
    frames = _frames_of(tmp_path / "spin")
    assert _shown(_sheet_tile(tmp_path, tmp_path / "spin"), frames) == FRAMES - 1


def test_a_chunked_batch_video_records_its_front(gl_ctx, tmp_path: Path):
    save(front_marked_box(), tmp_path, "box")
    (tmp_path / "m.toml").write_text(
        f'[defaults]\nsize = "64x64"\nmsaa = 0\nshade = "unlit"\nframes = {FRAMES}\nturntable = true\n\n'
        '[[job]]\nmodel = "box.glb"\nout = "spin.mp4"\n'
    )
    report = run_batch(str(tmp_path / "m.toml"), workers=1, chunk=4)  # three chunks, then the join
    assert report.outcomes[0].error is None
    frames = _frames_of(tmp_path / "spin.mp4")
    assert _shown(_sheet_tile(tmp_path, tmp_path / "spin.mp4"), frames) == FRAMES - 1


def test_other_cameras_show_their_first_frame(gl_ctx, tmp_path: Path):
    # a turntable from a --camera placed by hand has no front: nothing is recorded, frame 0 shows
    _render(tmp_path, "placed/", "--turntable", "--camera", "3,1,0.5")
    _render(tmp_path, "placed.mp4", "--turntable", "--camera", "3,1,0.5")
    for output in (tmp_path / "placed", tmp_path / "placed.mp4"):
        frames = _frames_of(output)
        assert len({frame.tobytes() for frame in frames}) > 1  # the frames differ: the first is told apart
        assert _shown(_sheet_tile(tmp_path, output), frames) == 0
    assert b"tEXt" not in (tmp_path / "placed" / "frame_0000.png").read_bytes()


@pytest.mark.parametrize("out", ["placed/", "placed.mp4"])
def test_a_renders_thumbnail_time_is_what_its_sheet_shows(gl_ctx, tmp_path: Path, out: str):
    # the render records the frame nearest 0.2 s (frame 6 at 30 fps), any camera: a later sheet shows it
    _render(tmp_path, out, "--turntable", "--camera", "3,1,0.5", "--thumbnail-time", "0.2")
    output = tmp_path / out.rstrip("/")
    frames = _frames_of(output)
    assert _shown(_sheet_tile(tmp_path, output), frames) == 6  # the render used to ignore it: frame 0
