"""The gallery: a static HTML page of every output, with the contact sheet beside it.

``write_gallery(items, "review/")`` writes::

    review/index.html       one card per output: a looping preview (videos) or the thumbnail,
                            its label, warnings, error and settings; links to the outputs
    review/sheet.png        the contact sheet (see :mod:`skinrender.review.sheet`)
    review/thumbs/0000.png  one thumbnail per output (the poster of its video)

Browsers play mp4 (H.264), webm and gif; image sequences and mov (ProRes) outputs are shown by
their thumbnail and linked. Links to the outputs are relative, so the page keeps working when the folder that
holds it and the renders is moved or served as it is.

A gallery is replaced whole or not at all: every thumbnail, the sheet and the page are first
written in full to temporaries beside their final names, and only then renamed into place, the
page last (:func:`skinrender.atomic.write_files`). A failure on the way (no space, an output that
cannot be read, an interrupt) leaves the earlier gallery exactly as it was, never its page over
new pictures; only the renames, which need no space and take microseconds, come after it. The folder itself is kept rather than swapped for a new one by a rename: it is the
user's (it may hold the renders themselves or other files, be open in a shell or served), so
its identity, permissions and other contents stay.

The page marks itself as skinrender's, in its head: ``<meta name="generator" content="skinrender
gallery">`` (in the file itself, so no marker file can come apart from it). A resumed batch
(``batch --skip-existing --gallery DIR``) refreshes a gallery with that mark without
``--overwrite``, and refuses any other ``index.html``: a page of the user's is never replaced.

Each thumbnail is the frame at its item's ``time`` (see :mod:`skinrender.review.items`); when
that frame is blank, the next covered one is shown and the card says so (``blank at 2 s; showing
2.5 s``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from skinrender.atomic import check_replaceable, write_files
from skinrender.errors import InputError, OutputExistsError
from skinrender.inputs import open_regular
from skinrender.output.lifecycle import make_folders, remove_empty_folders
from skinrender.pages import document, link, text
from skinrender.png import encode_png
from skinrender.review.items import ReviewItem
from skinrender.review.sheet import DEFAULT_COLUMNS, DEFAULT_THUMB_SIZE, check_layout, sheet_image, thumbnails

__all__ = ["GENERATOR", "PAGE_NAME", "SHEET_NAME", "THUMBS_FOLDER", "check_gallery_free", "made_here", "write_gallery"]

GENERATOR = "skinrender gallery"  # the page's generator: the mark of a gallery skinrender may refresh
MARK = f'<meta name="generator" content="{GENERATOR}">'
MARK_WITHIN = 4096  # bytes at the start of the page; document() puts the mark before the title
PAGE_NAME = "index.html"
SHEET_NAME = "sheet.png"
THUMBS_FOLDER = "thumbs"
PLAYABLE_VIDEOS = (".mp4", ".webm")


def _preview(item: ReviewItem, thumb: str | None, folder: Path, size: tuple[int, int]) -> str:
    """The card's picture: a looping muted video, the thumbnail, or a box saying there is none."""
    box = f'width="{size[0]}" height="{size[1]}"'
    if thumb is None:
        return f'<div class="preview missing" {box}>no picture</div>'
    poster = link(thumb, folder)
    shown = item.shown_file
    if Path(shown).suffix.lower() in PLAYABLE_VIDEOS:
        source = link(shown, folder)
        return (
            f'<a href="{source}"><video class="preview" src="{source}" poster="{poster}" {box} '
            f"autoplay loop muted playsinline></video></a>"
        )
    # A gif animates in an <img>. Frames show as their thumbnail, as on the sheet: transparency over
    # a checkerboard (which the preview's letterbox lacks), and the EXR and mov a browser cannot show.
    picture = link(shown, folder) if Path(shown).suffix.lower() == ".gif" else poster
    return f'<a href="{link(shown, folder)}"><img class="preview" src="{picture}" {box} alt=""></a>'


def _card(item: ReviewItem, thumb: str | None, folder: Path, size: tuple[int, int]) -> str:
    parts = [
        f'<article class="card{" failed" if item.error is not None else ""}">',
        _preview(item, thumb, folder, size),
        f"<h2>{text(item.label)}</h2>",
    ]
    if item.note is not None:
        parts.append(f'<p class="note">{text(item.note)}</p>')
    if item.files:
        files = (
            f"{len(item.files)} frames, {text(Path(item.files[0]).name)} to {text(Path(item.files[-1]).name)}"
            if len(item.files) > 1
            else text(Path(item.files[0]).name)
        )
        parts.append(f'<p class="dim"><a href="{link(item.shown_file, folder)}">{files}</a></p>')
    if item.error is not None:
        parts.append(f'<p class="error">{text(item.error)}</p>')
    if item.warnings:
        parts.append('<ul class="warnings">' + "".join(f"<li>{text(w)}</li>" for w in item.warnings) + "</ul>")
    if item.settings:
        rows = "".join(f"<tr><td>{text(k)}</td><td>{text(v)}</td></tr>" for k, v in item.settings.items())
        parts.append(f"<details><summary>settings</summary><table>{rows}</table></details>")
    return "".join(parts) + "</article>"


def made_here(page: str | Path) -> bool:
    """Whether ``page`` is a gallery page skinrender wrote: its head carries GENERATOR."""
    try:
        with open_regular(page) as file:
            head = file.read(MARK_WITHIN)
    except (OSError, InputError):
        return False
    return MARK.encode() in head


def check_gallery_free(out_dir: str | Path, overwrite: bool, refresh: bool = False) -> None:
    """Refuse, before any work, a gallery folder that holds a gallery unless ``overwrite`` (or,
    ``refresh``, one that skinrender wrote: :func:`made_here`), and one whose page or sheet is
    something other than a regular file (a FIFO, a device, a folder)."""
    page = Path(out_dir) / PAGE_NAME
    for path in (page, Path(out_dir) / SHEET_NAME):
        check_replaceable(path, hint="give another folder for the gallery")
    if overwrite or not os.path.lexists(page) or (refresh and made_here(page)):
        return
    if refresh:
        raise OutputExistsError(
            f"{page} exists and is not a gallery skinrender wrote (its head lacks {MARK}); "
            "give another folder for the gallery"
        )
    raise OutputExistsError(f"{page} exists; use --overwrite to replace the gallery")


def write_gallery(
    items: Sequence[ReviewItem],
    out_dir: str | Path,
    *,
    title: str = "skinrender review",
    columns: int = DEFAULT_COLUMNS,
    thumb_size: tuple[int, int] = DEFAULT_THUMB_SIZE,
    overwrite: bool = False,
    refresh: bool = False,
) -> Path:
    """Write the gallery page, its thumbnails and the contact sheet into ``out_dir``.

    Parameters
    ----------
    items : sequence of ReviewItem
    out_dir : str or Path
        Created if missing. A gallery already there (its ``index.html``) is one output: refused
        unless ``overwrite``, or ``refresh`` and skinrender wrote it (:func:`made_here`: a resumed
        batch refreshes its gallery, never a page of the user's), then replaced with its
        ``sheet.png`` and ``thumbs/``.
    title : str
    columns, thumb_size
        Of the contact sheet (see :func:`skinrender.review.sheet.contact_sheet`); ``thumb_size`` also
        sizes the page's previews.

    Returns
    -------
    Path
        The page, ``out_dir/index.html``.

    Raises
    ------
    OptionError
        ``columns`` or ``thumb_size`` out of range.
    OutputExistsError
        A gallery is in ``out_dir`` and neither ``overwrite`` nor ``refresh`` allows replacing it.
    OutputError
        A file cannot be written.
    """
    check_layout(columns, thumb_size)
    check_gallery_free(out_dir, overwrite, refresh)
    folder = Path(out_dir)
    created = make_folders(str(folder / THUMBS_FOLDER))
    try:
        page = _write_all(items, folder, title, columns, thumb_size)
    except BaseException:
        remove_empty_folders(created)  # a gallery folder this call made, left empty
        raise
    return page


def _write_all(
    items: Sequence[ReviewItem], folder: Path, title: str, columns: int, thumb_size: tuple[int, int]
) -> Path:
    """Make every file of the gallery in memory, then write them as one (module docstring)."""
    items, pictures = thumbnails(items, thumb_size)
    files: list[tuple[Path, bytes]] = []
    thumbs: list[str | None] = []
    for index, picture in enumerate(pictures):
        path = folder / THUMBS_FOLDER / f"{index:04d}.png"
        thumbs.append(None if picture is None else str(path))
        if picture is not None:
            files.append((path, encode_png(np.ascontiguousarray(picture))))
    sheet = folder / SHEET_NAME
    files.append((sheet, encode_png(sheet_image(items, columns=columns, thumb_size=thumb_size, pictures=pictures))))
    failed = sum(item.error is not None for item in items)
    summary = f"{len(items)} output{'s' if len(items) != 1 else ''}" + (f", {failed} failed" if failed else "")
    cards = "\n".join(_card(item, thumb, folder, thumb_size) for item, thumb in zip(items, thumbs))
    body = (
        f"<header><h1>{text(title)}</h1><p>{summary} &middot; "
        f'<a href="{link(sheet, folder)}">contact sheet</a></p></header>\n'
        f'<main class="grid" style="--thumb: {thumb_size[0]}px; --aspect: {thumb_size[0]} / {thumb_size[1]}">'
        f"\n{cards}\n</main>"
    )
    page = folder / PAGE_NAME
    files.append((page, document(title, body, generator=GENERATOR).encode("utf-8")))
    write_files(files, existing="overwrite")  # the policy was applied to the page before any work
    for old in (folder / THUMBS_FOLDER).glob("[0-9][0-9][0-9][0-9]*.png"):  # an earlier, larger gallery's
        if str(old) not in thumbs:
            old.unlink()
    return page
