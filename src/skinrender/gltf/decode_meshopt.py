"""EXT_meshopt_compression: compressed bufferViews -> plain bytes, before any accessor is read.

Decoding is meshoptimizer's own C++ decoder (the ``meshopt`` package, vendoring meshoptimizer 1.3),
which checks every length against the data and undoes the OCTAHEDRAL, QUATERNION and EXPONENTIAL
filters. Each decoded view becomes a buffer of its own and the view is pointed at it, so the accessor
reader, sparse accessors and images read it like any other view. Fallback buffers (the uncompressed
copy an older client would read) are never loaded.

What decoding allocates is the view's declared ``byteLength`` (``count x byteStride`` must fit in it;
a longer view is zero-padded), so that is what the budgets bound, before any view is decoded: each
view by ``max_accessor_bytes``, all of a file's by ``max_decoded_bytes`` (:func:`meshopt_decoded_sizes`,
checked with the other budgets in ``validate.check_limits``).
"""

from __future__ import annotations

from typing import Any

import meshopt
import numpy as np

from skinrender.errors import GltfValidationError
from skinrender.gltf.schema import Int, Issues, Obj, Ref, Str
from skinrender.limits import Limits, check_limit

__all__ = ["EXTENSION", "decode_meshopt_views", "is_fallback_buffer", "meshopt_decoded_sizes", "meshopt_issues"]

EXTENSION = "EXT_meshopt_compression"
VIEW = Obj(
    {
        "buffer": Ref("buffers"),
        "byteOffset": Int(0),
        "byteLength": Int(1),
        "byteStride": Int(1, 256),
        "count": Int(1),
        "mode": Str(("ATTRIBUTES", "TRIANGLES", "INDICES")),
        "filter": Str(("NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL")),
    },
    ("buffer", "byteLength", "byteStride", "count", "mode"),
)
# byteStride each filter allows (extension spec, "Filters").
FILTER_STRIDES = {"OCTAHEDRAL": (4, 8), "QUATERNION": (8,)}


def _ext(item: dict) -> Any:
    extensions = item.get("extensions")
    return extensions.get(EXTENSION) if isinstance(extensions, dict) else None


def is_fallback_buffer(buffer: dict) -> bool:
    """True for a buffer marked ``fallback``: only compressed views point into it, so it is never read."""
    ext = _ext(buffer)
    return isinstance(ext, dict) and ext.get("fallback") is True


def meshopt_issues(root: dict) -> Issues:
    """Issues of every EXT_meshopt_compression object, from the JSON alone (schema, sizes, strides)."""
    issues: Issues = []
    buffers = root.get("buffers", [])
    for i, view in enumerate(root.get("bufferViews", [])):
        ext = _ext(view)
        where = f"bufferViews[{i}].extensions.{EXTENSION}"
        if ext is None:
            if is_fallback_buffer(buffers[view["buffer"]]):
                issues.append(
                    (f"bufferViews[{i}]", f"is not compressed but points into fallback buffers[{view['buffer']}]")
                )
            continue
        found: Issues = []
        VIEW.check(ext, where, root, found)
        if found:
            issues += found
            continue
        mode, stride, count, filt = ext["mode"], ext["byteStride"], ext["count"], ext.get("filter", "NONE")
        end = ext.get("byteOffset", 0) + ext["byteLength"]
        if is_fallback_buffer(buffers[ext["buffer"]]):
            issues.append(
                (f"{where}.buffer", f"buffers[{ext['buffer']}] is a fallback buffer, which holds no compressed data")
            )
        elif end > buffers[ext["buffer"]]["byteLength"]:
            issues.append(
                (
                    where,
                    f"ends at byte {end:,} but buffers[{ext['buffer']}] has {buffers[ext['buffer']]['byteLength']:,}",
                )
            )
        if count * stride > view["byteLength"]:
            issues.append(
                (
                    where,
                    f"count {count:,} x byteStride {stride} is more than the view's byteLength {view['byteLength']:,}",
                )
            )
        if mode == "ATTRIBUTES" and stride % 4:
            issues.append((f"{where}.byteStride", f"{stride} must be a multiple of 4 for ATTRIBUTES"))
        if mode != "ATTRIBUTES" and stride not in (2, 4):
            issues.append((f"{where}.byteStride", f"{stride} must be 2 or 4 for {mode}"))
        if mode == "TRIANGLES" and count % 3:
            issues.append((f"{where}.count", f"{count:,} is not a multiple of 3 (TRIANGLES)"))
        if filt != "NONE" and mode != "ATTRIBUTES":
            issues.append((f"{where}.filter", f"{filt} is only allowed with mode ATTRIBUTES"))
        elif stride not in FILTER_STRIDES.get(filt, (stride,)):
            allowed = " or ".join(map(str, FILTER_STRIDES[filt]))
            issues.append((f"{where}.byteStride", f"{stride} is not allowed with filter {filt} (must be {allowed})"))
    return issues


def meshopt_decoded_sizes(root: dict) -> list[tuple[str, int]]:
    """(JSON path, bytes) of every compressed view, in file order: the byteLength decoding fills."""
    return [
        (f"bufferViews[{i}].extensions.{EXTENSION}", view["byteLength"])
        for i, view in enumerate(root.get("bufferViews", []))
        if _ext(view) is not None
    ]


def decode_meshopt_views(root: dict, buffers: list[bytes], path: str, limits: Limits) -> tuple[dict, list[bytes]]:
    """Return (root, buffers) with every compressed view decoded into a buffer appended at the end.

    ``root`` is a shallow copy whose ``bufferViews`` and ``buffers`` lists are new; the caller's
    object is unchanged. Corrupt data is a GltfValidationError naming the view (all views at once).

    Parameters
    ----------
    root : the validated glTF object (``meshopt_issues`` found nothing)
    buffers : the bytes of each buffer (fallback buffers empty)
    path : the file, for messages
    limits : max_accessor_bytes bounds each decoded view (``max_decoded_bytes``, their sum, is
        checked with the JSON's other budgets)
    """
    views = root.get("bufferViews", [])
    sizes = meshopt_decoded_sizes(root)
    if not sizes:
        return root, buffers
    for where, size in sizes:  # every view before any is decoded
        check_limit(limits, "max_accessor_bytes", size, path, where, "decoded bytes")
    root = {**root, "bufferViews": list(views), "buffers": list(root.get("buffers", []))}
    buffers = list(buffers)
    issues: Issues = []
    for i, view in enumerate(views):
        ext = _ext(view)
        if ext is None:
            continue
        where = f"bufferViews[{i}].extensions.{EXTENSION}"
        count, stride, mode = ext["count"], ext["byteStride"], ext["mode"]
        start = ext.get("byteOffset", 0)
        data = np.frombuffer(buffers[ext["buffer"]], np.uint8, count=ext["byteLength"], offset=start)
        try:
            filt = ext.get("filter", "NONE")
            decoded = meshopt.decode_gltf_buffer(data, count, stride, mode, None if filt == "NONE" else filt)
        except ValueError as exc:  # meshoptimizer reports malformed data as an error code, raised as ValueError
            issues.append((where, f"the {mode} data cannot be decoded ({exc}); the file is corrupt"))
            continue
        # The view keeps its byteLength (accessors were checked against it): a longer view is zero-padded.
        root["bufferViews"][i] = {k: v for k, v in view.items() if k != "extensions"} | {
            "buffer": len(buffers),
            "byteOffset": 0,
        }
        root["buffers"].append({"byteLength": view["byteLength"]})
        buffers.append(np.ascontiguousarray(decoded).tobytes().ljust(view["byteLength"], b"\0"))
    if issues:
        raise GltfValidationError(path, issues)
    return root, buffers
