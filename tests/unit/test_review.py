"""Review artefacts without a browser: thumbnails, the contact sheet's layout, finding outputs, the
gallery page's links and escaping. Expected pixels are worked by hand or by an index formula
independent of the box filter; media are made here with numpy and imageio-ffmpeg."""

from __future__ import annotations

import html.parser
import os
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import pytest

from fixtures.media import HOSTILE, flat_video, frames
from skinrender.errors import InputError, OptionError, OutputExistsError
from skinrender.golden import load_image, write_png
from skinrender.job import OutputSpec, RenderJob
from skinrender.review import ReviewItem, collect_items, contact_sheet, sheet_command, write_gallery, write_sheet
from skinrender.review.batch import render_settings
from skinrender.review.items import representative_frame
from skinrender.review.sheet import BACKGROUND, FAILED_CELL, LABEL_COLOUR, LABEL_HEIGHT, PAD, fit, thumbnail


def test_fit_averages_boxes_when_shrinking_and_repeats_pixels_when_enlarging():
    image = np.zeros((4, 4, 4), np.uint8)
    image[..., 3] = 255
    image[..., 0] = [[0, 40, 80, 120], [40, 80, 120, 160], [0, 0, 0, 0], [200, 200, 100, 100]]
    small = fit(image, (2, 2))
    np.testing.assert_allclose(small[..., 0], [[40, 120], [100, 50]])  # the mean of each 2x2 block
    large = fit(image[:2, :2], (4, 8))  # box 4 wide, 8 high: scale 2, aspect kept
    assert large.shape == (4, 4, 4)
    np.testing.assert_allclose(large[..., 0], np.repeat(np.repeat([[0, 40], [40, 80]], 2, 0), 2, 1))
    assert fit(np.zeros((100, 200, 4), np.uint8), (64, 64)).shape == (32, 64, 4)


def test_thumbnail_averages_premultiplied_colour_over_a_checkerboard(tmp_path: Path):
    # An opaque red pixel beside a fully transparent green one, shrunk to one pixel: the green must
    # not leak in. Premultiplied mean (127.5, 0, 0), alpha 127.5 / 255, over checker level 85:
    # 127.5 + 85 * 0.5 = 170 red, 42.5 -> 42 (round half to even) green and blue.
    image = np.array([[[255, 0, 0, 255], [0, 255, 0, 0]]], np.uint8)
    item = ReviewItem("edge", (str(write_png(tmp_path / "edge.png", image)),))
    picture, note = thumbnail(item, (1, 1))
    np.testing.assert_array_equal(picture, [[[170, 42, 42]]])
    assert note is None  # a covered frame is shown as it is


def test_contact_sheet_places_each_cell_and_its_label():
    # Three cells in two columns, boxes 16x16: cells are 24 wide, 16 + 16 + 8 = 40 high, 8 px margins.
    wide = np.full((8, 16, 3), 200, np.uint8)  # 16 wide, 8 high: centred 4 rows down
    tall = np.full((16, 8, 3), 100, np.uint8)  # centred 4 columns in
    sheet = contact_sheet([(wide, "a", False), (tall, "b", False), (None, "c", True)], columns=2, thumb_size=(16, 16))
    assert sheet.shape == (2 * 40 + 8, 2 * 24 + 8, 3)
    np.testing.assert_array_equal(sheet[12:20, 8:24], 200)
    np.testing.assert_array_equal(sheet[8:12, 8:24], np.broadcast_to(BACKGROUND, (4, 16, 3)))
    np.testing.assert_array_equal(sheet[8:24, 36:44], 100)
    np.testing.assert_array_equal(sheet[8:24, 32:36], np.broadcast_to(BACKGROUND, (16, 4, 3)))
    np.testing.assert_array_equal(sheet[48:64, 8:24], np.broadcast_to(FAILED_CELL, (16, 16, 3)))
    np.testing.assert_array_equal(sheet[48:88, 32:56], np.broadcast_to(BACKGROUND, (40, 24, 3)))  # no 4th cell
    label_a, label_c = sheet[24 : 24 + LABEL_HEIGHT, 8:24], sheet[64 : 64 + LABEL_HEIGHT, 8:24]
    assert (label_a == LABEL_COLOUR).all(axis=2).sum() >= 5  # full-ink pixels of the glyph
    assert ((label_c[..., 0] > 200) & (label_c[..., 1] < 150)).sum() >= 5  # a failed label is red
    assert not (label_c == LABEL_COLOUR).all(axis=2).any()


def test_long_and_non_latin_labels_are_cut_to_their_cell():
    image = np.full((16, 16, 3), 50, np.uint8)
    sheet = contact_sheet([(image, "x" * 200, False), (image, "日本語 clip", False)], thumb_size=(16, 16))
    gap = sheet[8 + 16 : 8 + 16 + LABEL_HEIGHT, 8 + 16 : 8 + 24]  # between the two cells' labels
    np.testing.assert_array_equal(gap, np.broadcast_to(BACKGROUND, gap.shape))
    assert (sheet[24:40, 32:48] != BACKGROUND).any()  # the second label was drawn (as '?')


def test_collect_items_groups_sequences_and_skips_hidden_and_other_files(tmp_path: Path):
    renders = tmp_path / "renders"
    (renders / "walk").mkdir(parents=True)
    shuffled = [write_png(renders / "walk" / f"frame_{k}.png", np.zeros((4, 4, 3), np.uint8)) for k in (10, 8, 9)]
    frames(renders / "pair", "a", 2)
    frames(renders / "pair", "b", 1)
    flat_video(renders / "spin.mp4", [0, 50])
    (renders / ".spin.mp4.123.part").write_bytes(b"partial")
    (renders / "notes.txt").write_text("not an output")
    (renders / ".hidden").mkdir()
    frames(renders / ".hidden", "x", 1)
    items = collect_items([renders])
    assert [(i.label, i.kind, len(i.files)) for i in items] == [
        ("renders/spin.mp4", "video", 1),
        ("renders/pair/a_####.png", "images", 2),
        ("renders/pair/b_####.png", "images", 1),
        ("renders/walk", "images", 3),
    ]
    assert items[3].files == tuple(str(shuffled[k]) for k in (1, 2, 0))  # 8, 9, 10: numeric order
    assert items[3].settings == {"frames": "3"} and items[3].shown_file == str(renders / "walk" / "frame_8.png")
    assert [i.label for i in collect_items([renders / "spin.mp4"])] == ["spin.mp4"]
    assert [i.label for i in collect_items([renders], exclude=[renders / "pair"])] == [
        "renders/spin.mp4",
        "renders/walk",
    ]


def test_collect_items_errors(tmp_path: Path):
    with pytest.raises(InputError, match="nothing.mp4: no such file or folder"):
        collect_items([tmp_path / "nothing.mp4"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="empty: no videos or PNG/EXR images to review"):
        collect_items([tmp_path / "empty"])
    (tmp_path / "a.txt").write_text("x")
    with pytest.raises(InputError, match=r"a.txt: not a video or image"):
        collect_items([tmp_path / "a.txt"])


@pytest.mark.parametrize("suffix", [".mp4", ".webm"])
def test_a_video_is_represented_by_the_frame_at_its_time(tmp_path: Path, suffix: str):
    video = flat_video(tmp_path / f"ramp{suffix}", [20 * k for k in range(10)])  # 10 fps: 0.3 s is frame 3
    for time, level in ((0.0, 0), (0.3, 60), (0.9, 180), (5.0, 180)):  # past the end: the last frame
        frame, _ = representative_frame(ReviewItem("ramp", (str(video),), time=time))
        assert frame.shape == (32, 32, 4) and (frame[..., 3] == 255).all()
        assert abs(float(frame[..., :3].mean()) - level) < 4, time


def test_an_undecodable_output_becomes_a_failed_cell_not_an_abort(tmp_path: Path):
    (tmp_path / "broken.mp4").write_bytes(b"not a video at all")
    good = frames(tmp_path / "good", "f", 1, size=(16, 16))
    items = [ReviewItem("broken", (str(tmp_path / "broken.mp4"),)), ReviewItem("good", (str(good[0]),))]
    sheet = load_image(write_sheet(items, tmp_path / "sheet.png", thumb_size=(16, 16)))
    np.testing.assert_array_equal(sheet[8:24, 8:24], np.broadcast_to(FAILED_CELL, (16, 16, 3)))
    np.testing.assert_array_equal(sheet[8:24, 32:48], 0)  # frame 0 of "good" is black
    page = write_gallery(items, tmp_path / "gallery", thumb_size=(16, 16)).read_text()
    assert "broken.mp4: not a readable video" in page and page.count('class="card failed"') == 1


def test_layout_options_are_checked(tmp_path: Path):
    item = [ReviewItem("x")]
    with pytest.raises(OptionError, match="columns=0"):
        write_sheet(item, tmp_path / "s.png", columns=0)
    with pytest.raises(OptionError, match=r"thumb_size=\(8, 100\)"):
        write_gallery(item, tmp_path / "g", thumb_size=(8, 100))


class _References(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.links: list[tuple[str, str, str]] = []  # (tag, attribute, url)
        self.tags: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append(tag)
        self.links += [(tag, name, value) for name, value in attrs if name in ("src", "href", "poster") and value]


def references(page: Path) -> _References:
    parser = _References()
    parser.feed(page.read_text())
    return parser


def test_gallery_links_every_file_relatively_and_escapes_all_input(tmp_path: Path):
    renders = tmp_path / "renders"
    video = flat_video(renders / "my clip #1.mp4", [0, 80, 160])
    sequence = frames(renders / "seq", "frame", 3)
    items = [
        ReviewItem(
            HOSTILE, (str(video),), {"size": "32x32", HOSTILE: "<b>bold</b>"}, ("<img src=x onerror=alert(1)>",)
        ),
        ReviewItem("seq", tuple(str(p) for p in sequence), {"frames": "3"}),
        ReviewItem("failed job", error="model <broken.glb> is corrupt"),
    ]
    out = tmp_path / "review"
    (out / "thumbs").mkdir(parents=True)
    write_png(out / "thumbs" / "0007.png", np.zeros((2, 2, 3), np.uint8))  # from an earlier, larger gallery
    page = write_gallery(items, out, title=f"title {HOSTILE}", thumb_size=(32, 32))
    source = page.read_text()
    assert "<script" not in source and "<b>" not in source and "<img src=x" not in source and "<broken" not in source
    assert "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt; &amp; &#x27;quotes&#x27;" in source
    assert "&lt;img src=x onerror=alert(1)&gt;" in source and "model &lt;broken.glb&gt; is corrupt" in source
    found = references(page)
    assert "script" not in found.tags and found.tags.count("video") == 1 and found.tags.count("article") == 3
    for tag, attribute, url in found.links:
        assert "://" not in url and not url.startswith("/"), url  # relative, nothing fetched from elsewhere
        target = out / unquote(url)
        assert target.is_file(), (tag, attribute, url)
    urls = {url for _, _, url in found.links}
    assert "../renders/my%20clip%20%231.mp4" in urls and "../renders/seq/frame_0000.png" in urls
    assert sorted(os.listdir(out / "thumbs")) == ["0000.png", "0001.png"]  # the failed job has none; 0007 is gone
    np.testing.assert_array_equal(load_image(out / "thumbs" / "0001.png"), np.full((21, 32, 3), 0))  # first frame
    sheet = load_image(out / "sheet.png")
    assert sheet.shape == (32 + LABEL_HEIGHT + 2 * PAD, 3 * (32 + PAD) + PAD, 3)


def test_sheet_command_writes_the_gallery_and_does_not_review_itself(tmp_path: Path):
    renders = tmp_path / "renders"
    frames(renders / "a", "frame", 2)
    flat_video(renders / "b.mp4", [10, 20])
    page = sheet_command([renders], renders / "review", columns=1, thumb_size=(24, 16))
    with pytest.raises(OutputExistsError, match="index.html exists; use --overwrite"):
        sheet_command([renders], renders / "review", columns=1, thumb_size=(24, 16))  # a rerun refuses
    page = sheet_command([renders], renders / "review", columns=1, thumb_size=(24, 16), overwrite=True)
    assert page == renders / "review" / "index.html"
    assert load_image(renders / "review" / "sheet.png").shape == (2 * (16 + LABEL_HEIGHT + PAD) + PAD, 24 + 2 * PAD, 3)
    assert page.read_text().count("<article") == 2 and "skinrender review: " in page.read_text()


def test_sheet_command_line(tmp_path: Path, capsys):
    from skinrender.cli import main

    renders = tmp_path / "renders"
    frames(renders / "a", "frame", 2)
    assert (
        main(["sheet", str(renders), "--out", str(tmp_path / "review"), "--columns", "1", "--thumb-size", "24x16"]) == 0
    )
    assert load_image(tmp_path / "review" / "sheet.png").shape == (16 + LABEL_HEIGHT + 2 * PAD, 24 + 2 * PAD, 3)
    assert main(["sheet", str(renders), "--out", str(tmp_path / "r2"), "--thumb-size", "24"]) == 2
    assert "--thumb-size 24: expected WIDTHxHEIGHT" in capsys.readouterr().err
    assert main(["sheet", str(renders), "--out", str(tmp_path / "review")]) == 2  # nothing replaced silently
    assert "use --overwrite" in capsys.readouterr().err
    assert main(["sheet", str(renders), "--out", str(tmp_path / "review"), "--overwrite"]) == 0


def test_render_settings_lists_every_set_field_by_its_dotted_name():
    settings = render_settings(RenderJob(model="fox.glb", timeline=None, output=OutputSpec("out.mp4")))
    assert settings["model"] == "fox.glb" and settings["output.path"] == "out.mp4"
    assert settings["image.width"] == "1280" and settings["time.fps"] == "30" and settings["camera.fov"] == "40"
    assert "camera.position" not in settings and "timeline" not in settings  # None: automatic or unset


def test_a_file_name_that_is_not_utf8_is_linked_by_its_bytes(tmp_path: Path):
    video = flat_video(tmp_path / "renders" / os.fsdecode(b"caf\xe9.mp4"), [0, 9])  # Latin-1 on disk
    page = write_gallery(collect_items([tmp_path / "renders"]), tmp_path / "review", thumb_size=(32, 32))
    source = page.read_text(encoding="utf-8")
    assert 'src="../renders/caf%E9.mp4"' in source and "renders/caf\ufffd.mp4" in source
    assert video.is_file()


def test_batch_refuses_an_existing_gallery_before_rendering(tmp_path: Path):
    from skinrender.batch import run_batch

    (tmp_path / "review").mkdir()
    (tmp_path / "review" / "index.html").write_text("an earlier gallery")
    with pytest.raises(OutputExistsError, match="use --overwrite to replace the gallery"):
        run_batch(str(tmp_path / "not-read.toml"), gallery=str(tmp_path / "review"))  # refused before the manifest
    assert (tmp_path / "review" / "index.html").read_text() == "an earlier gallery"
