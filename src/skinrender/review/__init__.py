"""Review artefacts: a contact sheet PNG and a static HTML gallery of rendered outputs.

Nothing here renders or imports moderngl; it reads outputs that already exist.

- :mod:`skinrender.review.items`: :class:`ReviewItem` (one output), :func:`collect_items` (find
  videos and image sequences in folders), :func:`representative_frame` (the frame at the item's
  ``time``, or the next covered one when it is blank: :func:`is_blank`).
- :mod:`skinrender.review.sheet`: :func:`write_sheet`, :func:`contact_sheet` (numpy layout).
- :mod:`skinrender.review.gallery`: :func:`write_gallery` (``index.html``, ``sheet.png``, ``thumbs/``),
  :func:`made_here` (the page's mark, which lets a resumed batch refresh its gallery).
- :mod:`skinrender.review.batch`: :func:`write_batch_gallery` (``skinrender batch --gallery``).
- :mod:`skinrender.pages`: the page skeleton and escaping the golden report shares.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from skinrender.review.batch import batch_items, write_batch_gallery
from skinrender.review.gallery import PAGE_NAME, SHEET_NAME, check_gallery_free, made_here, write_gallery
from skinrender.review.items import ReviewItem, collect_items, is_blank, representative_frame
from skinrender.review.sheet import DEFAULT_COLUMNS, DEFAULT_THUMB_SIZE, contact_sheet, write_sheet

__all__ = [
    "DEFAULT_COLUMNS",
    "DEFAULT_THUMB_SIZE",
    "PAGE_NAME",
    "SHEET_NAME",
    "ReviewItem",
    "batch_items",
    "check_gallery_free",
    "collect_items",
    "contact_sheet",
    "is_blank",
    "made_here",
    "representative_frame",
    "sheet_command",
    "write_batch_gallery",
    "write_gallery",
    "write_sheet",
]


def sheet_command(
    paths: Sequence[str | Path],
    out_dir: str | Path,
    *,
    columns: int = DEFAULT_COLUMNS,
    thumb_size: tuple[int, int] = DEFAULT_THUMB_SIZE,
    title: str | None = None,
    overwrite: bool = False,
    thumbnail_time: float | None = None,
    fps: float | None = None,
) -> Path:
    """``skinrender sheet PATH... --out DIR``: the contact sheet and gallery of the outputs in ``paths``.

    Parameters
    ----------
    paths : sequence of str or Path
        Videos, images, or folders (searched recursively; see :func:`collect_items`).
    out_dir : str or Path
        Receives ``index.html``, ``sheet.png`` and ``thumbs/``; not searched when inside ``paths``.
    columns : int
        Thumbnails per row of the sheet.
    thumb_size : (width, height)
        Size of each thumbnail's box, in pixels.
    title : str, optional
        Of the page (default: the paths given).
    thumbnail_time : float, optional
        Seconds after each output's first frame of the frame its thumbnail shows (default: the
        frame that a skinrender turntable records as facing the model's front, see
        :mod:`skinrender.output.front`; the first frame of any other output).
    fps : float, optional
        Frames per second of image sequences, for ``thumbnail_time`` (default: 30); videos carry theirs.

    Returns
    -------
    Path
        The page; the sheet is beside it, ``sheet.png``.

    Raises
    ------
    InputError
        A path is missing or holds nothing to review (exit 2).
    OptionError
        ``columns`` or ``thumb_size`` out of range (exit 2).
    OutputError
        The gallery cannot be written (exit 1).
    """
    items = [replace(item, time=thumbnail_time, fps=fps) for item in collect_items(paths, exclude=[out_dir])]
    shown = title if title is not None else "skinrender review: " + " ".join(str(p) for p in paths)
    return write_gallery(items, out_dir, title=shown, columns=columns, thumb_size=thumb_size, overwrite=overwrite)
