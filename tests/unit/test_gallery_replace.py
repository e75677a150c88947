"""A gallery is replaced whole or not at all: a rewrite that fails half way leaves the old one."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import numpy as np
import pytest

import skinrender.review.gallery as gallery
import skinrender.review.sheet as sheet
from fixtures.media import frames
from skinrender.errors import OutputError, OutputExistsError
from skinrender.golden import write_png
from skinrender.review import ReviewItem, sheet_command, write_gallery


def _snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` by its relative name, with its bytes."""
    return {
        os.path.relpath(os.path.join(root, name), folder): Path(root, name).read_bytes()
        for root, _, names in os.walk(folder)
        for name in names
    }


def _item(folder: Path, label: str, level: int) -> ReviewItem:
    folder.mkdir()
    return ReviewItem(label, (str(write_png(folder / "f.png", np.full((16, 16, 3), level, np.uint8))),))


def _two_galleries(tmp_path: Path) -> tuple[list[ReviewItem], Path]:
    """An earlier gallery written to ``review/``, and the items of its replacement (other pictures)."""
    old = [_item(tmp_path / f"old{i}", f"old {i}", 20 * i) for i in (1, 2)]
    new = [_item(tmp_path / f"new{i}", f"new {i}", 200 + i) for i in (1, 2)]
    out = tmp_path / "review"
    write_gallery(old, out, thumb_size=(16, 16))
    return new, out


def test_a_failure_while_making_the_page_leaves_the_old_gallery_intact(tmp_path: Path, monkeypatch):
    new, out = _two_galleries(tmp_path)
    before = _snapshot(out)
    calls = []

    def card_fails_on_the_second(*args):
        calls.append(args)
        if len(calls) == 2:
            raise OutputError("cannot read new 2")  # after the thumbnails and the sheet are made
        return "<article></article>"

    monkeypatch.setattr(gallery, "_card", card_fails_on_the_second)
    with pytest.raises(OutputError, match="cannot read new 2"):
        write_gallery(new, out, thumb_size=(16, 16), overwrite=True)
    assert _snapshot(out) == before  # same names, same bytes: no new thumbnail, sheet or temporary


def test_a_failure_writing_a_later_file_replaces_none_of_the_earlier_ones(tmp_path: Path, monkeypatch):
    new, out = _two_galleries(tmp_path)
    before = _snapshot(out)

    def no_space(*args, **kwargs):
        raise OutputError(f"no space left writing {out / 'sheet.png'}")

    monkeypatch.setattr(sheet, "contact_sheet", no_space)  # the sheet is made after the thumbnails
    with pytest.raises(OutputError, match="no space left"):
        write_gallery(new, out, thumb_size=(16, 16), overwrite=True)
    assert _snapshot(out) == before


def test_the_rewrite_replaces_everything_once_it_succeeds_and_keeps_the_folder(tmp_path: Path):
    new, out = _two_galleries(tmp_path)
    (out / "notes.txt").write_text("mine")  # the folder is the user's: other files stay
    identity = os.stat(out).st_ino
    before = _snapshot(out)
    write_gallery(new[:1], out, thumb_size=(16, 16), overwrite=True)
    after = _snapshot(out)
    assert os.stat(out).st_ino == identity and after["notes.txt"] == b"mine"
    assert sorted(after) == ["index.html", "notes.txt", "sheet.png", os.path.join("thumbs", "0000.png")]
    assert after["sheet.png"] != before["sheet.png"] and after["thumbs/0000.png"] != before["thumbs/0000.png"]
    assert "new 1" in after["index.html"].decode() and "old 1" not in after["index.html"].decode()


def test_a_fresh_gallery_that_fails_leaves_no_folder_behind(tmp_path: Path, monkeypatch):
    renders = tmp_path / "renders"
    frames(renders, "f", 1)
    monkeypatch.setattr(gallery, "_card", lambda *args: (_ for _ in ()).throw(OutputError("failed")))
    with pytest.raises(OutputError):
        sheet_command([renders], tmp_path / "review", thumb_size=(16, 16))
    assert sorted(os.listdir(tmp_path)) == ["renders"]


def test_a_page_or_sheet_that_is_a_fifo_is_refused_before_any_work(tmp_path: Path):
    new, out = _two_galleries(tmp_path)
    os.unlink(out / "sheet.png")
    os.mkfifo(out / "sheet.png")
    thumbs = _snapshot(out / "thumbs")
    with pytest.raises(OutputExistsError, match=r"sheet\.png is a FIFO \(named pipe\); skinrender only replaces"):
        write_gallery(new, out, thumb_size=(16, 16), overwrite=True)
    assert _snapshot(out / "thumbs") == thumbs and stat.S_ISFIFO(os.lstat(out / "sheet.png").st_mode)
    assert sorted(os.listdir(out)) == ["index.html", "sheet.png", "thumbs"]
