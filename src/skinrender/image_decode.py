"""Images decoded from bytes already read, in only the formats their role may hold.

Pillow's ``Image.open`` tries every format it knows unless told which: an EPS "texture" makes its
EPS plugin run Ghostscript (``gs`` from PATH) on the PostScript inside, and TIFF, BMP, ICO, PSD,
... each bring a parser of their own to an untrusted file. So every caller names its formats (a
glTF texture: PNG or JPEG, WebP through EXT_texture_webp; a ``diff`` or ``sheet`` input: PNG) and
nothing else is tried.

Pillow also has a decompression-bomb check of its own (``Image.MAX_IMAGE_PIXELS``: an error at
twice 89 M pixels) that no ``--limit`` reaches, so a 180 M-pixel texture that
``max_texture_pixels`` allows failed with Pillow's message. skinrender checks the header's size
against the job's limit (``max_texture_pixels``, ``max_diff_pixels``) before it decodes a pixel, so
Pillow's check is switched off while :func:`open_image` reads a header. It is a module global of
Pillow's, consulted only when ``Image.open`` reads the header, so it is set and restored under a
lock around that call alone: skinrender's decodes in several threads never race on it (other code
that opens an image in that instant, in another thread, would find the check off too).

::

    image = open_image(data, ("PNG",), fail)        # header only; fail(reason) makes the caller's error
    check_limit(..., image.width * image.height, ...)
    pixels = read_pixels(image, fail, mode="RGBA")   # the decode
"""

from __future__ import annotations

import io
import threading
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from PIL import Image

__all__ = ["open_image", "read_pixels"]

# Each format's name in messages and its signature: data that starts with an allowed format's
# signature but does not open is a damaged image of that format, anything else is another format.
_FORMATS = {
    "PNG": ("PNG", lambda data: data.startswith(b"\x89PNG\r\n\x1a\n")),
    "JPEG": ("JPEG", lambda data: data.startswith(b"\xff\xd8\xff")),
    "WEBP": ("WebP", lambda data: data[:4] == b"RIFF" and data[8:12] == b"WEBP"),
}
_BOMB_CHECK = threading.Lock()

Fail = Callable[[str], Exception]


def _reason(exc: Exception) -> str:
    return f"cannot decode the image ({type(exc).__name__}: {exc})"


def open_image(data: bytes, formats: Sequence[str], fail: Fail) -> Image.Image:
    """Pillow's lazy image of ``data``, its header read and no pixel decoded.

    Parameters
    ----------
    data : the file's bytes, already read (never reopened by name)
    formats : Pillow format names, of ``PNG``, ``JPEG`` and ``WEBP``; no other decoder is tried
    fail : makes the caller's error from a reason, e.g. ``lambda r: GltfLoadError(path, f"{where}: {r}")``

    Raises
    ------
    Exception
        ``fail(reason)``: not one of ``formats``, or a damaged header.
    """
    from PIL import Image  # here: Pillow and its plugins cost a model without textures (and every parser) 10 ms

    try:
        with _BOMB_CHECK:
            saved, Image.MAX_IMAGE_PIXELS = Image.MAX_IMAGE_PIXELS, None
            try:
                return Image.open(io.BytesIO(data), formats=list(formats))
            finally:
                Image.MAX_IMAGE_PIXELS = saved
    except Image.UnidentifiedImageError as exc:
        if any(_FORMATS[name][1](data) for name in formats):
            raise fail(_reason(exc)) from exc
        names = " or ".join(_FORMATS[name][0] for name in formats)
        raise fail(f"is not a {names} image (it starts with {data[:8]!r})") from None
    except MemoryError:
        raise  # out of memory is not a bad image
    except Exception as exc:  # decoders raise many types on corrupt input (SyntaxError, struct.error, ...)
        raise fail(_reason(exc)) from exc


def _frame(image: Image.Image, mode: str | None) -> np.ndarray:
    """One frame as imageio's Pillow plugin gives it: converted to ``mode``, or a palette applied
    and 32-bit grey (Pillow's 16-bit PNG) made 16-bit."""
    if mode is not None:
        image = image.convert(mode)
    elif image.mode == "P":
        image = image.convert(image.palette.mode if image.palette else "RGB")
    elif image.mode == "I":
        image = image.convert("I;16")
    return np.asarray(image)


def read_pixels(image: Image.Image, fail: Fail, *, mode: str | None = None, every_frame: bool = False) -> np.ndarray:
    """Decode an image from :func:`open_image`: (H, W[, C]), or (frames, H, W[, C]) with ``every_frame``.

    Raises
    ------
    Exception
        ``fail(reason)`` for data that cannot be decoded (a truncated stream, a bad checksum).
    """
    from PIL import ImageSequence

    try:
        if every_frame:
            return np.stack([_frame(frame, mode) for frame in ImageSequence.Iterator(image)])
        return _frame(image, mode)
    except MemoryError:
        raise
    except Exception as exc:  # see open_image
        raise fail(_reason(exc)) from exc
