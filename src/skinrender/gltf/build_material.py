"""Materials, texture references and images (decoded to (H, W, 4) uint8 with Pillow)."""

from __future__ import annotations

import os
from dataclasses import fields

import numpy as np

from skinrender.asset import Image, Material, Mesh, TextureRef, frozen_array
from skinrender.errors import GltfLoadError
from skinrender.gltf.document import Document, read_uri
from skinrender.gltf.ktx2 import decode_ktx2
from skinrender.gltf.texture_sources import (
    BASISU,
    KTX2_MAGIC,
    WEBP,
    extension_images,
    ktx2_summary,
    refuse_ktx2,
    texture_source,
    unread_images,
)
from skinrender.image_decode import open_image, read_pixels
from skinrender.limits import Limits, check_limit

__all__ = ["build_images", "build_materials", "missing_texcoord_warnings"]


TEXCOORD_SETS = 2  # the shaders read TEXCOORD_0 and TEXCOORD_1
TEXTURE_FORMATS = ("PNG", "JPEG")  # glTF's image/png and image/jpeg; WebP only through EXT_texture_webp


def build_materials(root: dict, warnings: list[str], ktx2: bool = False) -> tuple[Material, ...]:
    """Build every material: the core inputs plus KHR_materials_unlit, _emissive_strength, _ior and
    _specular, with KHR_texture_transform on any texture (with ``ktx2``, a texture whose only
    source is KHR_texture_basisu's refers to that image, to be described)."""
    out = []
    for i, mat in enumerate(root.get("materials", [])):
        where = f"materials[{i}]"
        pbr = mat.get("pbrMetallicRoughness", {})
        extensions = mat.get("extensions") or {}
        specular = extensions.get("KHR_materials_specular", {})

        def texture(info: dict | None, path: str, scale: float = 1.0, where: str = where) -> TextureRef | None:
            return _texture_ref(root, info, f"{where}.{path}", warnings, scale, ktx2)

        normal, occlusion = mat.get("normalTexture"), mat.get("occlusionTexture")
        out.append(
            Material(
                name=mat.get("name") or f"material_{i}",
                base_color_factor=_floats(pbr.get("baseColorFactor", (1.0, 1.0, 1.0, 1.0))),
                base_color_texture=texture(pbr.get("baseColorTexture"), "pbrMetallicRoughness.baseColorTexture"),
                metallic_factor=float(pbr.get("metallicFactor", 1.0)),
                roughness_factor=float(pbr.get("roughnessFactor", 1.0)),
                metallic_roughness_texture=texture(
                    pbr.get("metallicRoughnessTexture"), "pbrMetallicRoughness.metallicRoughnessTexture"
                ),
                normal_texture=texture(normal, "normalTexture", float(normal.get("scale", 1.0)) if normal else 1.0),
                occlusion_texture=texture(
                    occlusion, "occlusionTexture", float(occlusion.get("strength", 1.0)) if occlusion else 1.0
                ),
                emissive_factor=_floats(mat.get("emissiveFactor", (0.0, 0.0, 0.0))),
                emissive_texture=texture(mat.get("emissiveTexture"), "emissiveTexture"),
                emissive_strength=float(
                    extensions.get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)
                ),
                ior=float(extensions.get("KHR_materials_ior", {}).get("ior", 1.5)),
                specular_factor=float(specular.get("specularFactor", 1.0)),
                specular_texture=texture(
                    specular.get("specularTexture"), "extensions.KHR_materials_specular.specularTexture"
                ),
                specular_color_factor=_floats(specular.get("specularColorFactor", (1.0, 1.0, 1.0))),
                specular_color_texture=texture(
                    specular.get("specularColorTexture"), "extensions.KHR_materials_specular.specularColorTexture"
                ),
                alpha_mode=mat.get("alphaMode", "OPAQUE"),
                alpha_cutoff=float(mat.get("alphaCutoff", 0.5)),
                double_sided=bool(mat.get("doubleSided", False)),
                unlit="KHR_materials_unlit" in extensions,
            )
        )
    return tuple(out)


def missing_texcoord_warnings(meshes: tuple[Mesh, ...], materials: tuple[Material, ...]) -> list[str]:
    """One warning per primitive whose material reads a texture coordinate set the primitive lacks
    (the renderer then leaves that texture out)."""
    out = []
    for m, mesh in enumerate(meshes):
        for p, prim in enumerate(mesh.primitives):
            if prim.material is None:
                continue
            material = materials[prim.material]
            refs = [(f.name, getattr(material, f.name)) for f in fields(Material)]
            missing = [
                f"{name} (TEXCOORD_{ref.texcoord})"
                for name, ref in refs
                if isinstance(ref, TextureRef) and ref.texcoord >= len(prim.texcoords)
            ]
            if missing:
                out.append(
                    f"meshes[{m}].primitives[{p}]: material {material.name!r} reads texture coordinates the "
                    f"primitive does not have: {', '.join(missing)}; ignored"
                )
    return out


def _floats(values) -> tuple:
    return tuple(float(x) for x in values)


def _texture_ref(
    root: dict, info: dict | None, where: str, warnings: list[str], scale: float, ktx2: bool
) -> TextureRef | None:
    if info is None:
        return None
    texture = root["textures"][info["index"]]
    source = texture_source(texture, ktx2)
    if source is None:
        warnings.append(f"{where}: textures[{info['index']}] has no source image skinrender can read; ignored")
        return None
    transform = (info.get("extensions") or {}).get("KHR_texture_transform", {})
    texcoord = transform.get("texCoord", info.get("texCoord", 0))  # the extension's texCoord overrides
    if texcoord >= TEXCOORD_SETS:
        warnings.append(
            f"{where}: reads TEXCOORD_{texcoord}, but skinrender reads TEXCOORD_0 and TEXCOORD_1 only; texture ignored"
        )
        return None
    sampler = root["samplers"][texture["sampler"]] if "sampler" in texture else {}
    return TextureRef(
        image=source,
        texcoord=texcoord,
        wrap_s=sampler.get("wrapS", 10497),
        wrap_t=sampler.get("wrapT", 10497),
        mag_filter=sampler.get("magFilter"),
        min_filter=sampler.get("minFilter"),
        scale=scale,
        offset=_floats(transform.get("offset", (0.0, 0.0))),
        rotation=float(transform.get("rotation", 0.0)),
        uv_scale=_floats(transform.get("scale", (1.0, 1.0))),
    )


def build_images(
    doc: Document, buffers: list[bytes], limits: Limits, basisu: str = "refuse", warnings: list[str] | None = None
) -> tuple[Image, ...]:
    """Decode every image to (H, W, 4) uint8; any decoding failure is a GltfLoadError naming images[i].

    Images that textures name but never read (a fallback behind EXT_texture_webp, the KTX2 of
    KHR_texture_basisu) are not decoded: their pixels are (0, 0, 4).
    Images with the same source (bufferView or uri) are decoded once and share the pixels; the
    pixels of all distinct sources together are bounded by ``max_texture_pixels_total``.
    ``basisu`` (see :func:`~skinrender.gltf.validate.check_extensions`): KTX2 images are refused,
    decoded (:func:`~skinrender.gltf.ktx2.decode_ktx2`) or described: each then gets
    :attr:`Image.ktx2`, and one that a texture reads (it has no fallback) a warning in ``warnings``.
    """
    root = doc.json
    describe = basisu == "describe"
    unread = unread_images(root, basisu != "refuse")
    webp, ktx2_images = extension_images(root, WEBP), extension_images(root, BASISU)
    out = []
    decoded: dict[tuple[str, object], np.ndarray] = {}
    total = 0
    for i, image in enumerate(root.get("images", [])):
        where = f"images[{i}]"
        uri = image.get("uri")
        name = image.get("name") or (os.path.basename(uri) if uri and not uri.startswith("data:") else f"image_{i}")
        empty = frozen_array(np.zeros((0, 0, 4), np.uint8))
        if i in unread and not describe:
            out.append(Image(name, empty))
            continue
        source = ("bufferView", image["bufferView"]) if "bufferView" in image else ("uri", image.get("uri"))
        if source in decoded:
            out.append(Image(name, decoded[source]))
            continue
        if "bufferView" in image:
            view = root["bufferViews"][image["bufferView"]]
            start = view.get("byteOffset", 0)
            data = bytes(memoryview(buffers[view["buffer"]])[start : start + view["byteLength"]])
        elif "uri" in image:
            data = read_uri(doc, image["uri"], f"{where}.uri", limits)
        else:
            raise GltfLoadError(doc.path, f"{where}: has neither a uri nor a bufferView")
        summary = ktx2_summary(data) if data.startswith(KTX2_MAGIC) else ""
        if describe and summary:
            out.append(Image(name, empty, summary))
            if i not in unread and warnings is not None:  # a texture reads it: no fallback to render instead
                warnings.append(
                    f"{where}: {summary} (KHR_texture_basisu) cannot be decoded without the optional "
                    "transcoder (pip install 'skinrender[ktx2]'): render refuses it"
                )
            continue
        if i in unread:
            out.append(Image(name, empty))
            continue
        if summary and basisu == "decode" and i in ktx2_images:
            pixels = frozen_array(decode_ktx2(doc.path, where, data, limits))
        else:
            formats = TEXTURE_FORMATS + (("WEBP",) if i in webp else ())
            pixels = frozen_array(_decode(doc.path, where, data, formats, limits, basisu == "decode"))
        total += pixels.shape[0] * pixels.shape[1]
        check_limit(limits, "max_texture_pixels_total", total, doc.path, where, "decoded texture pixels in all")
        decoded[source] = pixels
        out.append(Image(name, pixels, summary))
    return tuple(out)


def _decode(
    path: str, where: str, data: bytes, formats: tuple[str, ...], limits: Limits, ktx2_decodes: bool
) -> np.ndarray:
    # The header gives the size before any pixel is decoded, so a 100k x 100k PNG costs nothing.
    if data.startswith(KTX2_MAGIC):
        raise refuse_ktx2(path, where, ktx2_decodes)

    def fail(reason: str) -> GltfLoadError:
        return GltfLoadError(path, f"{where}: {reason}")

    with open_image(data, formats, fail) as image:
        check_limit(limits, "max_texture_pixels", image.width * image.height, path, where, "pixels")
        pixels = read_pixels(image, fail, mode="RGBA")
    if pixels.ndim != 3 or pixels.shape[2] != 4:
        raise GltfLoadError(path, f"{where}: decoded to shape {pixels.shape}, expected (H, W, 4)")
    return np.ascontiguousarray(pixels, dtype=np.uint8)
