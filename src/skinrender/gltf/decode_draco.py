"""KHR_draco_mesh_compression: each compressed primitive -> the arrays of its accessors, before any is read.

Decoding is Google's Draco decoder (the ``DracoPy`` package). The extension maps each attribute
semantic to a Draco attribute *unique id*, so attributes are looked up by that id, never by order or
by Draco's attribute type (JOINTS and WEIGHTS are both "generic" to Draco). The decoded values take
the dtype, count and width of the primitive's own accessors (the accessor metadata stays the truth:
``normalized`` and ``sparse`` still apply when the accessor reader reads them). Morph targets are not
in the Draco data: they stay plain accessors, which the extension has writers store in the decoded
vertex order, so they are read as usual and validation checks their count against POSITION's.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import DracoPy
import numpy as np

from skinrender.gltf.accessors import COMPONENT_DTYPES, TYPE_SIZES
from skinrender.gltf.schema import Int, Issues, Map, Obj, Ref
from skinrender.limits import Limits, check_limit

__all__ = ["EXTENSION", "decode_draco", "draco_decoded_sizes", "draco_issues"]

EXTENSION = "KHR_draco_mesh_compression"
PRIMITIVE = Obj({"bufferView": Ref("bufferViews"), "attributes": Map(Int(0))}, ("bufferView", "attributes"))


def _draco_primitives(root: dict):
    """(JSON path, primitive, extension object) of every primitive that carries the extension."""
    for m, mesh in enumerate(root.get("meshes", [])):
        for p, prim in enumerate(mesh["primitives"]):
            extensions = prim.get("extensions")
            if isinstance(extensions, dict) and EXTENSION in extensions:
                yield f"meshes[{m}].primitives[{p}]", prim, extensions[EXTENSION]


def draco_issues(root: dict) -> Issues:
    """Issues of every KHR_draco_mesh_compression object, from the JSON alone."""
    issues: Issues = []
    for where, prim, ext in _draco_primitives(root):
        at = f"{where}.extensions.{EXTENSION}"
        found: Issues = []
        PRIMITIVE.check(ext, at, root, found)
        if found:
            issues += found
            continue
        if prim.get("mode", 4) != 4:
            issues.append((f"{where}.mode", "a Draco-compressed primitive must be TRIANGLES (mode 4)"))
        if "indices" not in prim:
            issues.append(
                (f"{where}.indices", "required with KHR_draco_mesh_compression (Draco reorders the vertices)")
            )
        for name in ext["attributes"]:
            if name not in prim["attributes"]:
                issues.append((f"{at}.attributes.{name}", "names an attribute the primitive does not have"))
    return issues


def _targets(prim: dict, ext: dict) -> dict[int, int | None]:
    """Accessor index -> Draco attribute unique id (None: the indices) of the accessors a primitive fills."""
    return {prim["indices"]: None} | {prim["attributes"][name]: uid for name, uid in ext["attributes"].items()}


def _decoded_bytes(acc: dict) -> int:
    return acc["count"] * TYPE_SIZES[acc["type"]] * 4  # as decoded: at most 4 bytes a component


def draco_decoded_sizes(root: dict) -> list[tuple[str, int]]:
    """(JSON path, bytes) of every accessor a Draco primitive fills, each once, in file order."""
    seen: dict[int, int] = {}
    for _, prim, ext in _draco_primitives(root):
        for index in _targets(prim, ext):
            seen.setdefault(index, _decoded_bytes(root["accessors"][index]))
    return [(f"accessors[{index}]", size) for index, size in seen.items()]


def decode_draco(root: dict, buffers: list[bytes], path: str, limits: Limits, issues: Issues) -> dict[int, np.ndarray]:
    """Decode every Draco primitive; return accessor index -> (count, components) array in the accessor's dtype.

    Problems in the data (corrupt stream, a missing attribute id, counts or values that do not fit
    the accessor) are appended to ``issues`` with the primitive's JSON path.

    Parameters
    ----------
    root : the validated glTF object (``draco_issues`` found nothing)
    buffers : the bytes of each buffer
    path : the file, for messages
    limits : max_accessor_bytes bounds each accessor filled (``max_decoded_bytes``, their sum, is
        checked with the JSON's other budgets)
    """
    for where, size in draco_decoded_sizes(root):  # every accessor before any primitive is decoded
        check_limit(limits, "max_accessor_bytes", size, path, where, "decoded bytes")
    streams = []
    for where, prim, ext in _draco_primitives(root):
        view = root["bufferViews"][ext["bufferView"]]
        start = view.get("byteOffset", 0)
        targets = _targets(prim, ext)
        streams.append(
            (where, ext, targets, bytes(memoryview(buffers[view["buffer"]])[start : start + view["byteLength"]]))
        )
    if not streams:
        return {}
    # DracoPy releases the GIL while it decodes, so the primitives of one file decode in parallel.
    with ThreadPoolExecutor(max_workers=min(len(streams), os.cpu_count() or 1)) as pool:
        meshes = list(pool.map(_decode, [data for *_, data in streams]))
    out: dict[int, np.ndarray] = {}
    for (where, ext, targets, _), mesh in zip(streams, meshes):
        at = f"{where}.extensions.{EXTENSION}"
        if isinstance(mesh, Exception):
            issues.append(
                (
                    at,
                    (
                        f"the Draco data in bufferViews[{ext['bufferView']}] cannot be decoded "
                        f"({type(mesh).__name__}: {mesh}); the file is corrupt"
                    ),
                )
            )
            continue
        if not isinstance(mesh, DracoPy.DracoMesh):
            issues.append((at, "the Draco data is a point cloud, not a triangle mesh"))
            continue
        by_id = {a["unique_id"]: a["data"] for a in mesh.attributes}
        faces = np.asarray(mesh.faces).reshape(-1, 1)
        for index, uid in targets.items():
            name = "indices" if uid is None else next(n for n, u in ext["attributes"].items() if u == uid)
            label = f"{where}.indices" if uid is None else f"{at}.attributes.{name}"
            if uid is not None and uid not in by_id:
                issues.append((label, f"Draco attribute id {uid} is not in the data (it has ids {sorted(by_id)})"))
                continue
            values = faces if uid is None else np.asarray(by_id[uid])
            values = values.reshape(len(values), -1)
            fitted = _fit(root["accessors"][index], values, f"accessors[{index}]")
            if isinstance(fitted, str):
                issues.append((label, fitted))
            else:
                out[index] = fitted
    return out


def _decode(data: bytes) -> object:
    try:
        return DracoPy.decode(data)
    except Exception as exc:
        return exc


def _fit(acc: dict, values: np.ndarray, name: str) -> np.ndarray | str:
    """``values`` as the accessor's (count, width) array of its componentType, or why they do not fit."""
    width = TYPE_SIZES[acc["type"]]
    if values.shape != (acc["count"], width):
        return (
            f"decodes to {values.shape[0]:,} x {values.shape[1]} values but {name} is {acc['count']:,} x {acc['type']}"
        )
    dtype = np.dtype(COMPONENT_DTYPES[acc["componentType"]]).newbyteorder("=")
    if dtype.kind in "iu" and len(values) and not np.can_cast(values.dtype, dtype):
        info = np.iinfo(dtype)
        lo, hi = values.min(), values.max()
        if lo < info.min or hi > info.max:
            return f"decodes to values {lo}..{hi}, outside the {dtype.name} range of {name}"
    return values.astype(dtype, copy=False)  # the decoder's own array: the accessor reader copies what it keeps
