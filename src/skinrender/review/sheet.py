"""The contact sheet: one thumbnail per output in a grid, each labelled, as one PNG.

Thumbnails are box-filtered in numpy (area averages of premultiplied colour, so a transparent
background does not darken the character's edges) and laid over a checkerboard where the render
is transparent. Labels use Pillow's built-in bitmap font: it needs no font file and draws the
same pixels everywhere. It has Latin-1 glyphs only; other characters are drawn as ``?`` (the HTML
page shows labels in full).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from skinrender.errors import InputError, OptionError
from skinrender.review.items import ReviewItem, representative_frame

__all__ = [
    "DEFAULT_COLUMNS",
    "DEFAULT_THUMB_SIZE",
    "check_layout",
    "contact_sheet",
    "fit",
    "sheet_image",
    "thumbnail",
    "thumbnails",
    "write_sheet",
]

DEFAULT_COLUMNS = 4
DEFAULT_THUMB_SIZE = (256, 144)
PAD = 8
LABEL_HEIGHT = 16  # the bitmap font is 11 px high
CHECKER = 8
BACKGROUND = np.array([32, 32, 32], np.float32)
CHECKER_LEVELS = (85.0, 119.0)
LABEL_COLOUR = np.array([230, 230, 230], np.float32)
FAILED_COLOUR = np.array([255, 107, 107], np.float32)
FAILED_CELL = np.array([64, 24, 24], np.float32)


def _box_axis(values: np.ndarray, size: int, axis: int) -> np.ndarray:
    """Resample ``values`` to ``size`` along ``axis``: the mean of each output pixel's source span
    when shrinking, the nearest source pixel when enlarging (spans of zero length)."""
    n = values.shape[axis]
    starts = np.arange(size) * n // size
    ends = np.arange(1, size + 1) * n // size
    sums = np.add.reduceat(values, starts, axis=axis)  # a zero-length span yields values[start]
    counts = np.maximum(ends - starts, 1).astype(np.float32)
    shape = [1] * values.ndim
    shape[axis] = size
    return sums / counts.reshape(shape)


def fit(image: np.ndarray, box: tuple[int, int]) -> np.ndarray:
    """Scale ``image`` to the largest size inside ``box`` that keeps its aspect ratio.

    Parameters
    ----------
    image : (H, W, 4) uint8
        sRGB, straight alpha.
    box : (width, height)

    Returns
    -------
    (h, w, 4) float32
        Premultiplied colour and alpha in 0..255, ``w <= width``, ``h <= height``.
    """
    height, width = image.shape[:2]
    scale = min(box[0] / width, box[1] / height)
    out_w, out_h = max(1, round(width * scale)), max(1, round(height * scale))
    rgba = image.astype(np.float32)
    rgba[..., :3] *= rgba[..., 3:] / 255.0
    return _box_axis(_box_axis(rgba, out_h, 0), out_w, 1)


def _checkerboard(height: int, width: int) -> np.ndarray:
    rows, columns = np.indices((height, width)) // CHECKER
    return np.where((rows + columns) % 2 == 0, *CHECKER_LEVELS).astype(np.float32)[..., None]


def thumbnail(item: ReviewItem, box: tuple[int, int]) -> tuple[np.ndarray, str | None]:
    """``item``'s representative frame fitted into ``box`` over a checkerboard, (h, w, 3) uint8, and
    its note (:func:`~skinrender.review.items.representative_frame`)."""
    frame, note = representative_frame(item)
    premultiplied = fit(frame, box)
    checker = _checkerboard(*premultiplied.shape[:2])
    over = premultiplied[..., :3] + checker * (1.0 - premultiplied[..., 3:] / 255.0)
    return np.round(over).astype(np.uint8), note


def thumbnails(items: Sequence[ReviewItem], box: tuple[int, int]) -> tuple[list[ReviewItem], list[np.ndarray | None]]:
    """The thumbnail of each item (None when it has no file).

    An item whose frame was blank comes back with its ``note`` saying which frame is shown. An
    output that cannot be decoded does not stop the review: its item comes back with ``error``
    saying why, and no thumbnail, so the sheet and page show it as failed.
    """
    checked, pictures = [], []
    for item in items:
        picture = None
        if item.kind != "none":
            try:
                picture, note = thumbnail(item, box)
                item = dataclasses.replace(item, note=note)
            except InputError as exc:
                item = dataclasses.replace(item, error=str(exc) if item.error is None else f"{item.error}; {exc}")
        checked.append(item)
        pictures.append(picture)
    return checked, pictures


def _font():
    from PIL import ImageFont

    return ImageFont.load_default_imagefont()


def _label_mask(font, label: str, width: int) -> np.ndarray:
    """Coverage (0..1) of ``label`` in the bitmap font, centred, cut with ``...`` to fit ``width`` pixels."""
    from PIL import Image, ImageDraw

    text = label.encode("latin-1", "replace").decode("latin-1")
    if font.getlength(text) > width:
        while text and font.getlength(text + "...") > width:
            text = text[:-1]
        text += "..."
    canvas = Image.new("L", (width, LABEL_HEIGHT))
    left = (width - int(font.getlength(text))) // 2  # under the thumbnail, which is centred too
    ImageDraw.Draw(canvas).text((left, (LABEL_HEIGHT - 11) // 2), text, fill=255, font=font)
    return np.asarray(canvas, np.float32)[..., None] / 255.0


def contact_sheet(
    cells: Sequence[tuple[np.ndarray | None, str, bool]],
    *,
    columns: int = DEFAULT_COLUMNS,
    thumb_size: tuple[int, int] = DEFAULT_THUMB_SIZE,
) -> np.ndarray:
    """Lay out labelled thumbnails in a grid.

    Parameters
    ----------
    cells : sequence of (thumbnail or None, label, failed)
        Thumbnails (h, w, 3) uint8 no larger than ``thumb_size``, centred in their box, or None for a
        dark red box. A failed cell's label is red.
    columns : int
        At most this many per row (fewer when there are fewer cells).
    thumb_size : (width, height)

    Returns
    -------
    (H, W, 3) uint8
        Each cell is ``width x (height + 16)`` pixels (thumbnail, then label), with 8 pixels
        between and around cells: ``W = c * (width + 8) + 8`` for ``c`` columns.
    """
    if not cells:
        raise InputError("a contact sheet needs at least one output")
    width, height = thumb_size
    columns = min(columns, len(cells))
    rows = math.ceil(len(cells) / columns)
    cell_w, cell_h = width + PAD, height + LABEL_HEIGHT + PAD
    sheet = np.empty((rows * cell_h + PAD, columns * cell_w + PAD, 3), np.float32)
    sheet[:] = BACKGROUND
    font = _font()
    for index, (image, label, failed) in enumerate(cells):
        top, left = PAD + (index // columns) * cell_h, PAD + (index % columns) * cell_w
        if image is None:
            sheet[top : top + height, left : left + width] = FAILED_CELL
        else:
            h, w = image.shape[:2]
            y, x = top + (height - h) // 2, left + (width - w) // 2
            sheet[y : y + h, x : x + w] = image
        region = sheet[top + height : top + height + LABEL_HEIGHT, left : left + width]
        colour = FAILED_COLOUR if failed else LABEL_COLOUR
        coverage = _label_mask(font, label, width)
        region[:] = region * (1.0 - coverage) + colour * coverage
    return np.round(sheet).astype(np.uint8)


def check_layout(columns: int, thumb_size: tuple[int, int]) -> None:
    if columns < 1:
        raise OptionError(f"columns={columns}: at least one column is needed")
    if len(thumb_size) != 2 or min(thumb_size) < 16 or max(thumb_size) > 4096:
        raise OptionError(f"thumb_size={thumb_size}: width and height must be 16 to 4096 pixels")


def sheet_image(
    items: Sequence[ReviewItem],
    *,
    columns: int = DEFAULT_COLUMNS,
    thumb_size: tuple[int, int] = DEFAULT_THUMB_SIZE,
    pictures: Sequence[np.ndarray | None] | None = None,
) -> np.ndarray:
    """The contact sheet of ``items`` as an (H, W, 3) uint8 image; arguments as :func:`write_sheet`."""
    check_layout(columns, thumb_size)
    if pictures is None:
        items, pictures = thumbnails(items, thumb_size)
    cells = [(picture, item.label, item.error is not None) for item, picture in zip(items, pictures)]
    return contact_sheet(cells, columns=columns, thumb_size=thumb_size)


def write_sheet(
    items: Sequence[ReviewItem],
    out_png: str | Path,
    *,
    columns: int = DEFAULT_COLUMNS,
    thumb_size: tuple[int, int] = DEFAULT_THUMB_SIZE,
    pictures: Sequence[np.ndarray | None] | None = None,
) -> Path:
    """Write the contact sheet of ``items`` to ``out_png`` (atomically).

    Parameters
    ----------
    items : sequence of ReviewItem
        An item with ``error`` set gets a red label; one without files (or whose file cannot be
        decoded) a dark red box.
    out_png : str or Path
        The PNG to write; its folder must exist.
    columns, thumb_size
        See :func:`contact_sheet`.
    pictures : sequence of (h, w, 3) uint8 or None, optional
        The items' thumbnails for ``thumb_size``, already made by :func:`thumbnails`; made here
        when not given.

    Raises
    ------
    OptionError
        ``columns`` or ``thumb_size`` out of range.
    OutputError
        The PNG cannot be written.
    """
    from skinrender.golden import write_png

    image = sheet_image(items, columns=columns, thumb_size=thumb_size, pictures=pictures)
    return write_png(out_png, image, existing="overwrite")
