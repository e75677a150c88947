"""load_asset: a .glb/.gltf path -> a validated, immutable Asset.

Steps, each refusing bad input with one of our errors before the next allocates anything:
read + sniff (GltfLoadError) -> schema and structural rules (GltfValidationError, all issues at
once) -> extensionsRequired (UnsupportedFeatureError) -> limits (ResourceLimitError) -> buffers ->
EXT_meshopt_compression views and KHR_draco_mesh_compression primitives decoded -> decode and
build, collecting data-dependent issues -> Asset.

``motion_only=True`` is the planning load (a batch's manifest decides each job's frames from it):
the same checks of the file as a whole, its nodes, skins and clips, but no meshes, materials,
images or lights, so no geometry read or Draco-decoded, no tangents generated (EXT_meshopt_compression
views are still decoded: a clip's data may be in them). A model whose mesh data is broken passes it
and is refused when its job loads it to render, with the same message.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from skinrender.asset import Asset, Instance, Nodes, Skin, frozen_array
from skinrender.errors import GltfLoadError, GltfValidationError
from skinrender.gltf.accessors import AccessorReader
from skinrender.gltf.build_anim import build_clips
from skinrender.gltf.build_lights import build_lights
from skinrender.gltf.build_material import build_images, build_materials, missing_texcoord_warnings
from skinrender.gltf.build_mesh import build_meshes
from skinrender.gltf.build_nodes import build_nodes
from skinrender.gltf.decode_draco import decode_draco
from skinrender.gltf.decode_meshopt import decode_meshopt_views, is_fallback_buffer
from skinrender.gltf.document import Document, read_document, read_uri
from skinrender.gltf.ktx2 import installed
from skinrender.gltf.tangents import with_generated_tangents
from skinrender.gltf.validate import check_extensions, check_limits, validate
from skinrender.limits import Limits

__all__ = ["load_asset"]


def load_asset(
    path: str | os.PathLike, *, limits: Limits | None = None, ktx2: bool = False, motion_only: bool = False
) -> Asset:
    """Load and validate a glTF 2.0 file (.glb, .gltf with files beside it, or embedded .gltf).

    Parameters
    ----------
    path : the file; its format is sniffed from the first bytes, not the extension
    limits : resource limits; ``Limits()`` when omitted
    ktx2 : without a KTX2 decoder (:mod:`skinrender.gltf.ktx2`), describe KHR_texture_basisu's
        KTX2 images from their headers, with a warning, instead of refusing them (for ``info``:
        they are not decoded, so the asset cannot be rendered); with one they are decoded anyway
    motion_only : the planning load (module docstring): an Asset of nodes, skins and clips, with no
        instances, meshes, materials, images or lights

    Raises
    ------
    GltfLoadError, GltfValidationError, UnsupportedFeatureError, ResourceLimitError
    """
    limits = limits or Limits()
    doc = read_document(path, limits)
    root = doc.json
    issues = validate(root)
    if issues:
        raise GltfValidationError(doc.path, issues)
    basisu = "decode" if installed() else "describe" if ktx2 else "refuse"
    warnings = check_extensions(root, doc.path, basisu)
    check_limits(root, doc.path, limits)
    buffers = _load_buffers(doc, limits)
    root, buffers = decode_meshopt_views(root, buffers, doc.path, limits)
    doc = dataclasses.replace(doc, json=root)

    issues = []
    # The file's numbers may hold NaN or infinity (signalling NaNs too): the builders report them as
    # issues, so arithmetic on them on the way there must not raise floating-point warnings first.
    with np.errstate(all="ignore"):
        draco = {} if motion_only else decode_draco(root, buffers, doc.path, limits, issues)
        reader = AccessorReader(root, buffers, doc.path, limits, draco)
        nodes = build_nodes(root, warnings)
        skins = _build_skins(root, reader, nodes)
        issues += [
            (f"skins[{s}].inverseBindMatrices", "contains values that are not finite")
            for s, skin in enumerate(skins)
            if not np.isfinite(skin.inverse_bind).all()
        ]
        if motion_only:
            clips = build_clips(root, reader, nodes.sorted_index, issues, warnings)
            if issues:
                raise GltfValidationError(doc.path, issues)
            return Asset(
                path=doc.path,
                nodes=nodes,
                meshes=(),
                skins=skins,
                instances=(),
                materials=(),
                images=(),
                clips=clips,
                lights=(),
                extensions_used=tuple(root.get("extensionsUsed", [])),
                generator=root["asset"].get("generator", ""),
                warnings=tuple(warnings),
            )
        instances = _build_instances(root, nodes)
        bound: dict[int, list[tuple[int, int]]] = {}
        for inst in instances:
            if inst.skin is not None:
                bound.setdefault(inst.mesh, []).append((inst.skin, len(skins[inst.skin].joints)))
        materials = build_materials(root, warnings, basisu != "refuse")
        meshes = build_meshes(root, reader, bound, issues, warnings)
        clips = build_clips(root, reader, nodes.sorted_index, issues, warnings)
        lights = build_lights(root, nodes, warnings)
    if issues:
        raise GltfValidationError(doc.path, issues)
    warnings += missing_texcoord_warnings(meshes, materials)
    meshes = with_generated_tangents(meshes, materials)  # on sound data only: indices in range, all finite
    images = build_images(doc, buffers, limits, basisu, warnings)
    return Asset(
        path=doc.path,
        nodes=nodes,
        meshes=meshes,
        skins=skins,
        instances=instances,
        materials=materials,
        images=images,
        clips=clips,
        lights=lights,
        extensions_used=tuple(root.get("extensionsUsed", [])),
        generator=root["asset"].get("generator", ""),
        warnings=tuple(warnings),
    )


def _load_buffers(doc: Document, limits: Limits) -> list[bytes]:
    """The bytes of every buffer: the GLB BIN chunk (buffer 0 without uri), a data: URI or a file."""
    out = []
    for i, buf in enumerate(doc.json.get("buffers", [])):
        where = f"buffers[{i}]"
        if is_fallback_buffer(buf):
            out.append(b"")  # only compressed views point here, and each is decoded into a buffer of its own
            continue
        if "uri" in buf:
            data = read_uri(doc, buf["uri"], f"{where}.uri", limits)
        elif i == 0 and doc.bin is not None:
            data = doc.bin
        else:
            raise GltfLoadError(doc.path, f"{where}: has no uri and the file has no GLB BIN chunk for it")
        if len(data) < buf["byteLength"]:
            raise GltfLoadError(
                doc.path,
                f"{where}: byteLength is {buf['byteLength']:,} but only {len(data):,} bytes are there; "
                "the data looks truncated",
            )
        out.append(data)
    return out


def _build_skins(root: dict, reader: AccessorReader, nodes: Nodes) -> tuple[Skin, ...]:
    skins = []
    for s, skin in enumerate(root.get("skins", [])):
        joints = nodes.sorted_index[np.asarray(skin["joints"], dtype=np.int64)].astype(np.int32)
        if "inverseBindMatrices" in skin:
            # Column-major in the file: reshape gives the transpose of each matrix.
            ibm = reader.read(skin["inverseBindMatrices"]).astype(np.float64).reshape(-1, 4, 4).transpose(0, 2, 1)
        else:
            ibm = np.broadcast_to(np.eye(4), (len(joints), 4, 4)).copy()
        skins.append(Skin(skin.get("name") or f"skin_{s}", frozen_array(joints), frozen_array(ibm)))
    return tuple(skins)


def _build_instances(root: dict, nodes: Nodes) -> tuple[Instance, ...]:
    """One Instance per node of the shown scene that has a mesh, in sorted order."""
    raw = root.get("nodes", [])
    out = []
    for i in np.flatnonzero(nodes.in_scene):
        node = raw[nodes.gltf_index[i]]
        if "mesh" in node:
            out.append(Instance(int(i), node["mesh"], node.get("skin")))
    return tuple(out)
