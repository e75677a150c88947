"""Which image a texture reads: EXT_texture_webp before ``source``; KHR_texture_basisu never (KTX2 is refused).

A texture may name an image in an extension and keep a PNG/JPEG ``source`` as the fallback for
clients without it. WebP is decoded (Pillow), so its source wins. KTX2 (Basis Universal) is not:
the fallback is used, and an image that is KTX2 and must be read is refused by name.
"""

from __future__ import annotations

from skinrender.errors import UnsupportedFeatureError
from skinrender.gltf.schema import Issues, Obj, Ref

__all__ = [
    "BASISU",
    "KTX2_MAGIC",
    "WEBP",
    "refuse_ktx2",
    "texture_source",
    "texture_source_issues",
    "unread_images",
    "webp_images",
]

WEBP = "EXT_texture_webp"
BASISU = "KHR_texture_basisu"
KTX2_MAGIC = b"\xabKTX 20\xbb\r\n\x1a\n"
SOURCE = Obj({"source": Ref("images")})


def _extensions(texture: dict) -> dict:
    extensions = texture.get("extensions")
    return extensions if isinstance(extensions, dict) else {}


def texture_source(texture: dict) -> int | None:
    """The image index a texture reads: its EXT_texture_webp source, else ``source``, else None."""
    webp = _extensions(texture).get(WEBP)
    if isinstance(webp, dict) and "source" in webp:
        return webp["source"]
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


def unread_images(root: dict) -> set[int]:
    """Images that textures name but never read: KHR_texture_basisu sources and fallbacks behind a WebP source.

    They are not decoded (every other image is, so a broken one is still reported).
    """
    named, read = set(), set()
    for texture in root.get("textures", []):
        for name in (WEBP, BASISU):
            ext = _extensions(texture).get(name)
            if isinstance(ext, dict) and "source" in ext:
                named.add(ext["source"])
        if "source" in texture:
            named.add(texture["source"])
        source = texture_source(texture)
        if source is not None:
            read.add(source)
    return named - read


def webp_images(root: dict) -> set[int]:
    """Images that an EXT_texture_webp source names: the only ones that may be WebP (core glTF
    images are PNG or JPEG)."""
    found = set()
    for texture in root.get("textures", []):
        ext = _extensions(texture).get(WEBP)
        if isinstance(ext, dict) and "source" in ext:
            found.add(ext["source"])
    return found


def refuse_ktx2(path: str, where: str) -> UnsupportedFeatureError:
    """The error for a KTX2 image that a texture must read."""
    return UnsupportedFeatureError(
        f"{path}: {where}: is a KTX2 (Basis Universal) image; skinrender does not support {BASISU} and cannot "
        "decode it. Give the texture a PNG, JPEG or WebP source (the extension's fallback), or re-export with those"
    )
