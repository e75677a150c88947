"""Which image a texture reads: EXT_texture_webp before ``source``; KHR_texture_basisu only without one.

A texture may name an image in an extension and keep a PNG/JPEG ``source`` as the fallback for
clients without it. WebP is decoded (Pillow), so its source wins. A KTX2 (Basis Universal) image is
lossy, so the fallback is preferred; without one it is decoded by the optional transcoder
(:mod:`skinrender.gltf.ktx2`), or, where that is not installed, refused by name. ``info`` only
describes a model, so there a KTX2 image is described from its header (:func:`ktx2_summary`).
"""

from __future__ import annotations

import struct

from skinrender.errors import UnsupportedFeatureError
from skinrender.gltf.schema import Issues, Obj, Ref

__all__ = [
    "BASISU",
    "KTX2_MAGIC",
    "WEBP",
    "extension_images",
    "ktx2_summary",
    "refuse_ktx2",
    "texture_source",
    "texture_source_issues",
    "unread_images",
]

WEBP = "EXT_texture_webp"
BASISU = "KHR_texture_basisu"
KTX2_MAGIC = b"\xabKTX 20\xbb\r\n\x1a\n"
SOURCE = Obj({"source": Ref("images")})


def _extensions(texture: dict) -> dict:
    extensions = texture.get("extensions")
    return extensions if isinstance(extensions, dict) else {}


def texture_source(texture: dict, ktx2: bool = False) -> int | None:
    """The image index a texture reads: its EXT_texture_webp source, else ``source``, else (with
    ``ktx2``, when the KTX2 image is only described) its KHR_texture_basisu source, else None."""
    extensions = _extensions(texture)
    webp = extensions.get(WEBP)
    if isinstance(webp, dict) and "source" in webp:
        return webp["source"]
    basisu = extensions.get(BASISU)
    if ktx2 and "source" not in texture and isinstance(basisu, dict):
        return basisu.get("source")
    return texture.get("source")


def texture_source_issues(root: dict) -> Issues:
    """Issues of the image references inside EXT_texture_webp and KHR_texture_basisu."""
    issues: Issues = []
    for t, texture in enumerate(root.get("textures", [])):
        for name in (WEBP, BASISU):
            ext = _extensions(texture).get(name)
            if ext is not None:
                SOURCE.check(ext, f"textures[{t}].extensions.{name}", root, issues)
    return issues


def unread_images(root: dict, ktx2: bool = False) -> set[int]:
    """Images that textures name but never read: KHR_texture_basisu sources and fallbacks behind a WebP source.

    They are not decoded (every other image is, so a broken one is still reported). ``ktx2``: see
    :func:`texture_source`.
    """
    named, read = set(), set()
    for texture in root.get("textures", []):
        for name in (WEBP, BASISU):
            ext = _extensions(texture).get(name)
            if isinstance(ext, dict) and "source" in ext:
                named.add(ext["source"])
        if "source" in texture:
            named.add(texture["source"])
        source = texture_source(texture, ktx2)
        if source is not None:
            read.add(source)
    return named - read


def extension_images(root: dict, extension: str) -> set[int]:
    """Images that the source of ``extension`` (WEBP, BASISU) names: the only ones that may be WebP,
    or KTX2 (core glTF images are PNG or JPEG)."""
    found = set()
    for texture in root.get("textures", []):
        ext = _extensions(texture).get(extension)
        if isinstance(ext, dict) and "source" in ext:
            found.add(ext["source"])
    return found


# The KTX2 header after the identifier: vkFormat, typeSize, pixelWidth, pixelHeight, pixelDepth,
# layerCount, faceCount, levelCount, supercompressionScheme (KTX 2.0 specification, section 3).
KTX2_HEADER = struct.Struct("<9I")
BASIS_LZ = 1  # supercompressionScheme of ETC1S; UASTC has vkFormat 0 (undefined) and no BasisLZ


def ktx2_summary(data: bytes) -> str:
    """What the header of the KTX2 image ``data`` says: size, levels and codec, e.g.
    ``"KTX2 64x64, 1 level, ETC1S"``; ``"KTX2, header truncated"`` when it is short."""
    if len(data) < len(KTX2_MAGIC) + KTX2_HEADER.size:
        return "KTX2, header truncated"
    fmt, _, width, height, _, _, _, levels, scheme = KTX2_HEADER.unpack_from(data, len(KTX2_MAGIC))
    codec = "ETC1S" if scheme == BASIS_LZ else "UASTC" if fmt == 0 else f"vkFormat {fmt}"
    levels = max(levels, 1)  # 0 asks the reader to make the mipmaps: one level is stored
    return f"KTX2 {width}x{height}, {levels} level{'s' if levels > 1 else ''}, {codec}"


def refuse_ktx2(path: str, where: str, decodes: bool = False) -> UnsupportedFeatureError:
    """The error for a KTX2 image that a texture must read; with ``decodes`` (the transcoder is
    installed) it is read through a core ``source``, which glTF keeps for PNG and JPEG."""
    if decodes:
        return UnsupportedFeatureError(
            f"{path}: {where}: is a KTX2 (Basis Universal) image named by a texture's core source, which must be "
            f"PNG or JPEG; name it in the texture's {BASISU} extension instead"
        )
    return UnsupportedFeatureError(
        f"{path}: {where}: is a KTX2 (Basis Universal) image; skinrender does not support {BASISU} and cannot "
        "decode it without the optional transcoder: install it (pip install 'skinrender[ktx2]'), or give the "
        "texture a PNG, JPEG or WebP source (the extension's fallback), or re-export with those"
    )
