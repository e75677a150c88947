"""KTX2 (KHR_texture_basisu) images to RGBA8 with Basis Universal's transcoder, when it is installed.

The optional ``opengl_basisu`` package (``pip install skinrender[ktx2]``) wraps Binomial's
basis_universal transcoder; it transcodes ETC1S and UASTC, the two codecs the extension allows.
Without it KTX2 images are refused by name, as before.
"""

from __future__ import annotations

import importlib
import importlib.util
from types import ModuleType

import numpy as np

from skinrender.errors import GltfLoadError
from skinrender.gltf.texture_sources import refuse_ktx2
from skinrender.limits import Limits, check_limit

__all__ = ["decode_ktx2", "decoder", "installed"]
TRANSCODER = "opengl_basisu"


def installed() -> bool:
    """Whether the transcoder is installed, found without importing it: the import costs about
    0.06 s, which only a file with a KTX2 image to decode should pay (every load asks)."""
    return importlib.util.find_spec(TRANSCODER) is not None


def decoder() -> ModuleType | None:
    """The ``opengl_basisu`` module, or None when it is not installed (or cannot be imported)."""
    try:
        return importlib.import_module(TRANSCODER)
    except ImportError:
        return None


def decode_ktx2(path: str, where: str, data: bytes, limits: Limits) -> np.ndarray:
    """Level 0 of the KTX2 image ``data`` as (H, W, 4) uint8, row 0 at the top, colours as stored
    (sRGB or linear, as the texture's role reads them, like PNG).

    The header's size is checked against ``max_texture_pixels`` before anything is transcoded;
    damaged data is a GltfLoadError naming ``where``.
    """
    basisu = decoder()
    if basisu is None:  # installed() found it, but it does not import: as if it were not there
        raise refuse_ktx2(path, where)
    try:
        texture = basisu.open(data)
    except basisu.BasisuError as error:
        raise GltfLoadError(path, f"{where}: cannot decode the KTX2 image: {error}") from None
    check_limit(limits, "max_texture_pixels", texture.width * texture.height, path, where, "pixels")
    try:
        pixels = texture.transcode(basisu.Target.RGBA8).data
    except (basisu.BasisuError, IndexError) as error:
        raise GltfLoadError(path, f"{where}: cannot decode the KTX2 image: {error}") from None
    return np.ascontiguousarray(pixels, dtype=np.uint8)
