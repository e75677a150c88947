"""PNG frames: :func:`skinrender.png.encode_png` written into an image sequence's temporary file."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from skinrender.atomic import TemporaryOutput
from skinrender.png import encode_png

__all__ = ["save_png"]


def save_png(
    out: TemporaryOutput,
    image: np.ndarray,
    depth: np.ndarray | None = None,
    *,
    alpha: bool = True,
    text: Mapping[str, str] | None = None,
) -> None:
    """Write ``image`` (see :func:`encode_png`) with its tEXt chunks ``text`` into the temporary
    ``out``; ``depth`` is not stored in PNG."""
    out.file.write(encode_png(image, alpha=alpha, text=text))
