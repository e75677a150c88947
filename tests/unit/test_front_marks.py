"""The frame facing the model's front, recorded inside skinrender's outputs and read back by
``skinrender sheet``: a video's comment, each PNG frame's tEXt chunk, each EXR frame's header.

No GL: outputs are written through ``open_writer`` with frames made here, whose frame k carries a
white square at column k (so a thumbnail tells which frame it shows); tests/gl/test_review_front.py
renders real turntables."""

from __future__ import annotations

import io
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import OpenEXR
import pytest
from PIL import Image

from skinrender.golden import load_image
from skinrender.job import OutputSpec
from skinrender.output import open_writer, parse_target
from skinrender.output.completeness import frames_comment, parse_comment, video_frames, video_is_complete
from skinrender.output.front import HEAD_BYTES, recorded_front
from skinrender.png import encode_png
from skinrender.review import ReviewItem, collect_items, representative_frame, sheet_command

SIZE = 16
FRAMES = 6


def _picture(k: int) -> np.ndarray:
    image = np.full((SIZE, SIZE, 4), (48, 48, 48, 255), np.uint8)
    image[4:8, 2 * k : 2 * k + 2] = 255
    return image


def _mark(image: np.ndarray) -> int:
    """Which frame ``image`` is (full size, or scaled by a whole number): its white square's column / 2."""
    columns = np.flatnonzero((image[..., :3] > 200).all(axis=2).any(axis=0))
    return int(columns[0] * SIZE // image.shape[1]) // 2


def _write(out: Path, *, front: int | None, first_number: int = 0, frames: range = range(FRAMES)) -> None:
    """The frames ``frames`` written as skinrender's writer writes them to ``out`` (a video or a sequence)."""
    target = parse_target(str(out), frame_count=FRAMES, first_number=first_number)
    linear = target.format == "exr"
    with open_writer(
        target,
        fps=10,
        width=SIZE,
        height=SIZE,
        alpha=False,
        spec=OutputSpec(path=str(out), crf=0),
        frames=(frames[0], frames[-1]),
        count=len(frames),
        front=front,
    ) as writer:
        for k in frames:
            image = _picture(k)
            writer.write(k, (image / 255.0).astype(np.float32) if linear else image)
        writer.close()


def _chunks(data: bytes) -> list[tuple[bytes, bytes]]:
    """(type, data) of every chunk of a PNG file."""
    at, found = 8, []
    while at < len(data):
        (length,) = struct.unpack_from(">I", data, at)
        found.append((data[at + 4 : at + 8], data[at + 8 : at + 8 + length]))
        at += 12 + length
    return found


def _description(path: Path) -> str:
    command = [imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(path)]
    return subprocess.run(command, capture_output=True, timeout=60, check=False).stderr.decode()


# -- written ----------------------------------------------------------------------------------------


def test_every_png_frame_records_the_number_of_the_frame_facing_the_front(tmp_path: Path):
    _write(tmp_path / "spin" / "", front=4, first_number=1001)
    files = sorted((tmp_path / "spin").iterdir())
    assert [f.name for f in files] == [f"frame_{1001 + k:04d}.png" for k in range(FRAMES)]
    for file in files:
        data = file.read_bytes()
        chunks = _chunks(data)
        assert [kind for kind, _ in chunks] == [b"IHDR", b"sRGB", b"tEXt", b"IDAT", b"IEND"]
        assert chunks[2][1] == b"skinrender\x00front=1005"  # the file number of frame 4
        with Image.open(file) as image:
            assert image.text == {"skinrender": "front=1005"}  # a standard tEXt chunk, as PNG tools read it
        assert recorded_front(data[:HEAD_BYTES]) == 1005


def test_every_exr_frame_records_it_in_its_header(tmp_path: Path):
    _write(tmp_path / "exr" / "####.exr", front=2)
    for k in range(FRAMES):
        with OpenEXR.File(str(tmp_path / "exr" / f"{k:04d}.exr"), header_only=True) as exr:
            assert exr.header()["frontFrame"] == 2
        assert recorded_front((tmp_path / "exr" / f"{k:04d}.exr").read_bytes()[:HEAD_BYTES]) == 2


@pytest.mark.parametrize("fmt", ["mp4", "webm", "mov"])
def test_a_video_records_its_place_in_the_file_after_the_frame_count(tmp_path: Path, fmt: str):
    video = tmp_path / f"spin.{fmt}"
    _write(video, front=4, frames=range(2, FRAMES))  # a frame range: frame 4 is the third in the file
    assert parse_comment(_description(video)) == (4, 2)
    assert video_frames(str(video)) == (4, 4) and video_is_complete(str(video), 4)  # the count still reads


def test_outputs_of_other_cameras_record_nothing(tmp_path: Path):
    _write(tmp_path / "still" / "", front=None)
    _write(tmp_path / "still.mp4", front=None)
    data = (tmp_path / "still" / "frame_0000.png").read_bytes()
    assert b"tEXt" not in data and recorded_front(data) is None
    assert parse_comment(_description(tmp_path / "still.mp4")) == (FRAMES, None)
    assert frames_comment(FRAMES) == f"skinrender frames={FRAMES}"  # as older skinrender wrote it


def test_the_mark_changes_no_pixel_and_diff_sees_none(tmp_path: Path):
    image = np.random.default_rng(3).integers(0, 256, (9, 7, 4), dtype=np.uint8)
    plain, marked = tmp_path / "plain.png", tmp_path / "marked.png"
    plain.write_bytes(encode_png(image))
    marked.write_bytes(encode_png(image, text={"skinrender": "front=3"}))
    assert b"tEXt" not in plain.read_bytes()  # golden images and everything else stay byte for byte as they were
    np.testing.assert_array_equal(load_image(marked), image)
    diff = [sys.executable, "-m", "skinrender", "diff", str(plain), str(marked), "--tolerance", "0", "--max-rms", "0"]
    diff += ["--max-bad-pixels", "0", "--json", "-"]
    result = subprocess.run(diff, capture_output=True, timeout=120, check=False)
    assert result.returncode == 0 and '"max_abs": 0.0' in result.stdout.decode()


def test_a_mark_that_does_not_parse_is_no_mark(tmp_path: Path):
    good = encode_png(_picture(0), text={"skinrender": "front=3"})
    assert recorded_front(good) == 3
    broken = bytearray(good)
    broken[good.index(b"front=3") + 6] = ord("4")  # the CRC no longer matches
    assert recorded_front(bytes(broken)) is None
    assert recorded_front(encode_png(_picture(0), text={"skinrender": "front=" + "9" * 5000})) is None
    assert recorded_front(encode_png(_picture(0), text={"skinrender": "frames=3"})) is None
    assert recorded_front(encode_png(_picture(0), text={"Software": "front=3"})) is None  # another keyword
    assert recorded_front(good[:40]) is None  # cut off before the chunk ends
    assert recorded_front(b"GIF89a") is None and recorded_front(b"") is None
    # a tEXt chunk after the pixels is not looked for (skinrender writes its own before them)
    body = b"tEXtskinrender\x00front=3"
    plain = encode_png(_picture(0))
    late = plain[:-12] + struct.pack(">I", len(body) - 4) + body + struct.pack(">I", zlib.crc32(body)) + plain[-12:]
    with Image.open(io.BytesIO(late)) as image:
        image.load()
        assert image.text == {"skinrender": "front=3"}  # a valid chunk, only in the wrong place
    assert recorded_front(late) is None


# -- read by the sheet --------------------------------------------------------------------------------


@pytest.mark.parametrize("out", ["seq/", "film/", "exr/####.exr", "spin.mp4", "spin.webm"])
def test_the_sheet_shows_the_frame_an_output_records(tmp_path: Path, out: str):
    _write(tmp_path / "r" / out, front=4, first_number=1001 if out == "film/" else 0)
    [item] = collect_items([tmp_path / "r"])
    picture, note = representative_frame(item)
    assert _mark(picture) == 4 and note is None
    if item.kind == "images":
        assert item.front == 4 and Path(item.shown_file).name.startswith(("frame_0004", "frame_1005", "0004"))
    page = sheet_command([tmp_path / "r"], tmp_path / "review", thumb_size=(SIZE * 2, SIZE * 2))
    assert _mark(load_image(page.parent / "thumbs" / "0000.png")) == 4


@pytest.mark.parametrize("out", ["seq/", "spin.mp4"])
def test_thumbnail_time_wins_over_the_mark(tmp_path: Path, out: str):
    _write(tmp_path / "r" / out, front=4)
    page = sheet_command([tmp_path / "r"], tmp_path / "review", thumb_size=(SIZE, SIZE), thumbnail_time=0.2, fps=10)
    assert _mark(load_image(page.parent / "thumbs" / "0000.png")) == 2
    [item] = collect_items([tmp_path / "r"])
    picture, _ = representative_frame(ReviewItem(item.label, item.files, time=0.0, fps=10, front=item.front))
    assert _mark(picture) == 0  # 0 s is the first frame, not "no time given"


def test_outputs_without_a_mark_show_their_first_frame(tmp_path: Path):
    _write(tmp_path / "r" / "still" / "", front=None)
    _write(tmp_path / "r" / "old.mp4", front=None)  # an older skinrender's video: "skinrender frames=6"
    items = collect_items([tmp_path / "r"])
    assert [item.front for item in items] == [None, None]
    assert [_mark(representative_frame(item)[0]) for item in items] == [0, 0]


def test_a_recorded_frame_missing_from_the_folder_gives_the_first(tmp_path: Path):
    _write(tmp_path / "seq" / "", front=4, frames=range(3))  # a frame range that holds no frame 4
    [item] = collect_items([tmp_path / "seq"])
    assert item.front is None and _mark(representative_frame(item)[0]) == 0
