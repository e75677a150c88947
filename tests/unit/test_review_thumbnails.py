"""Which frame stands for an output: a turntable's frame facing the front, --thumbnail-time, the
next covered frame after a blank one (flagged on the page), and a resumed batch refreshing its
gallery. No GL: outputs are PNG frames and videos made here, and batches whose frames all exist
already render nothing (tests/gl/test_review_front.py renders a real turntable)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest

from skinrender.batch import run_batch
from skinrender.camera import facing_frame
from skinrender.errors import OutputExistsError
from skinrender.golden import load_image, write_png
from skinrender.job import CameraSpec
from skinrender.review import ReviewItem, is_blank, representative_frame, sheet_command, write_gallery

GREY = (48, 48, 48, 255)


def _picture(mark: int | None, size: int = 16) -> np.ndarray:
    """A grey frame with, unless ``mark`` is None, a white square whose column is ``mark``: a
    covered frame that tells which one it is; None leaves it blank (the background alone)."""
    image = np.empty((size, size, 4), np.uint8)
    image[:] = GREY
    if mark is not None:
        image[4:8, mark : mark + 2] = 255
    return image


def _sequence(folder: Path, marks: list[int | None]) -> list[str]:
    folder.mkdir(parents=True, exist_ok=True)
    return [str(write_png(folder / f"frame_{k:04d}.png", _picture(m))) for k, m in enumerate(marks)]


def _mark(image: np.ndarray) -> int | None:
    """The column of the white square in a frame (full size or a thumbnail scaled by a whole number)."""
    columns = np.flatnonzero((image[..., :3] > 200).all(axis=2).any(axis=0))
    return None if len(columns) == 0 else int(columns[0] * 16 // image.shape[1])


# -- a turntable's front ---------------------------------------------------------------------------


def test_facing_frame_is_the_turntable_frame_whose_azimuth_is_nearest_the_front():
    # Azimuth of frame i: the start azimuth + 360 * turns(i); the front is azimuth 0 (mod 360).
    # Default orbit 30 deg, 12 frames, one turn: 30 + 30 i, so frame 11 is at 360 = the front
    # (the middle frame, 6, is at 210: nearly the back; frame 0 is 30 deg round).
    assert facing_frame(CameraSpec(turntable=True), range(12), 12, 0.1) == 11
    # Azimuth 90, 4 frames: 90, 180, 270, 360: frame 3.
    assert facing_frame(CameraSpec(turntable=True, azimuth=90), range(4), 4, 0.1) == 3
    # --view back (180), 2 turns over 8 frames: 180 + 90 i: frames 2 and 6 face the front; the first wins.
    assert facing_frame(CameraSpec(turntable=True, view="back", turns=2), range(8), 8, 0.1) == 2
    # --turn-seconds 2 at 0.25 s a frame: 45 i + 30 deg; frame 7 is at 345 (15 off), frame 8 at 390 (30 off).
    assert facing_frame(CameraSpec(turn_seconds=2, azimuth=30), range(10), 10, 0.25) == 7
    # Only the frames rendered count: frames 2..5 of the default 12 (90 .. 180 deg): frame 2.
    assert facing_frame(CameraSpec(turntable=True), range(2, 6), 12, 0.1) == 2
    # No turntable, or an explicit camera (placed by the user, no front): the first frame.
    assert facing_frame(CameraSpec(azimuth=180), range(3, 9), 12, 0.1) == 3
    assert facing_frame(CameraSpec(turntable=True, position=(0.0, 1.0, 5.0)), range(12), 12, 0.1) == 0


def _batch_folder(tmp_path: Path, job: str, marks: list[int | None]) -> Path:
    """A manifest of one 16x16 job over the embedded dancer whose frames all exist already, as
    ``marks`` draws them: ``--skip-existing`` keeps them all, so the batch renders nothing."""
    (tmp_path / "m.toml").write_text(
        f'[defaults]\nsize = "16x16"\nmsaa = 0\nfps = 10\nframes = {len(marks)}\n\n[[job]]\nout = "out/"\n{job}\n'
    )
    _sequence(tmp_path / "out", marks)
    return tmp_path


def _thumbnail_mark(gallery: Path) -> int | None:
    return _mark(load_image(gallery / "thumbs" / "0000.png"))


def test_a_turntable_batch_gallery_shows_the_frame_facing_the_front(tmp_path: Path):
    # 12 frames of a one-turn turntable from 30 deg: frame 11 faces the front (see above); each
    # frame's square sits in its own column, so the thumbnail says which frame it is.
    folder = _batch_folder(tmp_path, "turntable = true", [k for k in range(12)])
    run_batch(str(folder / "m.toml"), existing="skip", gallery=str(folder / "g"))
    assert _thumbnail_mark(folder / "g") == 11  # before: the middle frame, 6, the back view


def test_thumbnail_time_picks_the_batch_jobs_frame(tmp_path: Path):
    folder = _batch_folder(tmp_path, "turntable = true\nthumbnail_time = 0.3", [k for k in range(12)])
    run_batch(str(folder / "m.toml"), existing="skip", gallery=str(folder / "g"))
    assert _thumbnail_mark(folder / "g") == 3  # 0.3 s at 10 fps
    (folder / "m.toml").write_text((folder / "m.toml").read_text().replace("0.3", "99"))
    run_batch(str(folder / "m.toml"), existing="skip", gallery=str(folder / "g"))
    assert _thumbnail_mark(folder / "g") == 11  # past the end: the last frame


# -- blank frames ---------------------------------------------------------------------------------


def test_is_blank_means_nothing_covered():
    assert is_blank(_picture(None))
    assert not is_blank(_picture(3))
    transparent = np.random.default_rng(1).integers(0, 256, (8, 8, 4), dtype=np.uint8)
    transparent[..., 3] = 0  # colour under zero alpha is not coverage
    assert is_blank(transparent)
    noisy = _picture(None)
    noisy[..., :3] += np.random.default_rng(2).integers(0, 5, (16, 16, 1), dtype=np.uint8)  # 48..52
    assert is_blank(noisy)  # within two levels of the median: a lossy video's background
    assert not is_blank(np.concatenate([_picture(None)[:8], np.full((8, 16, 4), 60, np.uint8)]))


def test_a_blank_frame_falls_back_to_the_next_covered_one_and_the_page_says_so(tmp_path: Path):
    files = _sequence(tmp_path / "seq", [0, None, None, 9, 12])
    at_one = ReviewItem("seq", tuple(files), time=1.0, fps=1.0)  # frame 1: blank, then 2: blank, then 3
    picture, note = representative_frame(at_one)
    assert _mark(picture) == 9 and note == "blank at 1 s; showing 3 s"
    wraps = _sequence(tmp_path / "wrap", [5, 7, None])
    picture, note = representative_frame(ReviewItem("wrap", tuple(wraps), time=2.0, fps=1.0))
    assert _mark(picture) == 5 and note == "blank at 2 s; showing 0 s"  # on from the start, as a turntable turns
    empty = _sequence(tmp_path / "empty", [None, None])
    picture, note = representative_frame(ReviewItem("empty", tuple(empty), fps=4.0))
    assert is_blank(picture) and note == "blank at 0 s, and so are the 1 frames after it"
    page = write_gallery([at_one, ReviewItem("covered", tuple(files))], tmp_path / "g", thumb_size=(16, 16))
    source = page.read_text()
    assert source.count('<p class="note">') == 1 and '<p class="note">blank at 1 s; showing 3 s</p>' in source
    assert _mark(load_image(tmp_path / "g" / "thumbs" / "0000.png")) == 9


def _video(path: Path, marks: list[int | None], fps: int = 10) -> Path:
    writer = imageio_ffmpeg.write_frames(
        str(path), (16, 16), fps=fps, codec="libx264", macro_block_size=1, output_params=["-crf", "0"],
        ffmpeg_log_level="error",
    )  # fmt: skip
    writer.send(None)
    for mark in marks:
        writer.send(np.ascontiguousarray(_picture(mark)[..., :3]).tobytes())
    writer.close()
    return path


def test_a_video_blank_at_its_time_shows_the_next_covered_frame(tmp_path: Path):
    video = _video(tmp_path / "v.mp4", [1, None, None, None, None, 10, 12])
    picture, note = representative_frame(ReviewItem("v", (str(video),), time=0.2))  # frame 2 at 10 fps
    assert _mark(picture) == 10 and note == "blank at 0.2 s; showing 0.5 s"
    picture, note = representative_frame(ReviewItem("v", (str(video),)))
    assert _mark(picture) == 1 and note is None


# -- --thumbnail-time on the sheet ----------------------------------------------------------------


def _cli(*words: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "skinrender", *words], capture_output=True, text=True, timeout=120, check=False
    )


def test_sheet_thumbnail_time_chooses_the_frame(tmp_path: Path):
    _sequence(tmp_path / "renders" / "seq", [0, 3, 6, 9])
    _video(tmp_path / "renders" / "v.mp4", [0, 3, 6, 9], fps=4)
    args = [str(tmp_path / "renders"), "--thumb-size", "16x16", "--out"]
    done = _cli("sheet", *args, str(tmp_path / "first"))
    assert done.returncode == 0, done.stderr
    assert [_mark(load_image(tmp_path / "first" / "thumbs" / f"000{k}.png")) for k in (0, 1)] == [0, 0]
    done = _cli("sheet", *args, str(tmp_path / "later"), "--thumbnail-time", "0.5", "--fps", "4")
    assert done.returncode == 0, done.stderr
    assert [_mark(load_image(tmp_path / "later" / "thumbs" / f"000{k}.png")) for k in (0, 1)] == [6, 6]  # frame 2
    done = _cli("sheet", *args, str(tmp_path / "bad"), "--thumbnail-time", "-1")
    assert done.returncode == 2 and "--thumbnail-time" in done.stderr and "Traceback" not in done.stderr
    sheet_command([tmp_path / "renders"], tmp_path / "api", thumb_size=(16, 16), thumbnail_time=0.25, fps=4)
    assert _mark(load_image(tmp_path / "api" / "thumbs" / "0001.png")) == 3  # the sequence (after v.mp4)


# -- a resumed batch refreshes its gallery ----------------------------------------------------------


def test_a_resumed_batch_refreshes_the_gallery_it_made_and_refuses_a_foreign_one(tmp_path: Path):
    folder = _batch_folder(tmp_path, "", [2, 4])
    gallery = folder / "g"
    run_batch(str(folder / "m.toml"), existing="skip", gallery=str(gallery))
    assert '<meta name="generator" content="skinrender gallery">' in (gallery / "index.html").read_text()
    assert _thumbnail_mark(gallery) == 2
    write_png(folder / "out" / "frame_0000.png", _picture(8), existing="overwrite")  # what the resumed batch finds
    run_batch(str(folder / "m.toml"), existing="skip", gallery=str(gallery))  # before: refused, the gallery exists
    assert _thumbnail_mark(gallery) == 8
    with pytest.raises(OutputExistsError, match="use --overwrite to replace the gallery"):
        run_batch(str(folder / "m.toml"), gallery=str(gallery))  # not resuming: still refused
    mine = folder / "mine"
    mine.mkdir()
    (mine / "index.html").write_text("<!doctype html><title>my notes</title>")
    with pytest.raises(OutputExistsError, match="not a gallery skinrender wrote"):
        run_batch(str(folder / "m.toml"), existing="skip", gallery=str(mine))
    assert (mine / "index.html").read_text() == "<!doctype html><title>my notes</title>"
    assert sorted(p.name for p in mine.iterdir()) == ["index.html"]


def test_the_command_line_resumes_a_batch_with_its_gallery(tmp_path: Path):
    folder = _batch_folder(tmp_path, "", [2, 4])
    words = ["batch", str(folder / "m.toml"), "--skip-existing", "--quiet", "--gallery", str(folder / "g")]
    for _ in range(2):
        done = _cli(*words)
        assert done.returncode == 0, done.stderr
    assert _thumbnail_mark(folder / "g") == 2
    (folder / "g" / "index.html").write_text("a page of the user's")
    done = _cli(*words)
    assert done.returncode == 2 and "not a gallery skinrender wrote" in done.stderr
    assert (folder / "g" / "index.html").read_text() == "a page of the user's"
