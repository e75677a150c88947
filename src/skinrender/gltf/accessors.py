"""Accessor -> numpy array: every componentType, normalized ints, byteStride, byteOffset, sparse.

Sizes are checked against the bufferView and buffer (``accessor_issues``) before anything is
allocated, so ``count: 2**31`` fails at once. Decoding is a strided view of the buffer
(``np.ndarray(buffer=..., strides=...)``) copied once, never a Python loop over elements.
"""

from __future__ import annotations

import numpy as np

from skinrender.errors import GltfValidationError
from skinrender.gltf.schema import Issues
from skinrender.limits import Limits, check_limit

__all__ = [
    "COMPONENT_DTYPES",
    "FLOAT",
    "TYPE_SIZES",
    "AccessorReader",
    "accessor_issues",
    "buffer_view_issues",
    "element_layout",
]

COMPONENT_DTYPES = {5120: "<i1", 5121: "<u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
COMPONENT_SIZES = {ctype: np.dtype(name).itemsize for ctype, name in COMPONENT_DTYPES.items()}
# three.js getNormalizedComponentScale: signed values clamp at -1 (e.g. -128 / 127).
NORMALIZED_SCALE = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
# (columns, rows) of each element; vectors are one column.
TYPE_SHAPES = {
    "SCALAR": (1, 1),
    "VEC2": (1, 2),
    "VEC3": (1, 3),
    "VEC4": (1, 4),
    "MAT2": (2, 2),
    "MAT3": (3, 3),
    "MAT4": (4, 4),
}
TYPE_SIZES = {name: c * r for name, (c, r) in TYPE_SHAPES.items()}
FLOAT = 5126  # componentType of 32-bit floats


def element_layout(component_type: int, type_name: str) -> tuple[int, int, int, int, int]:
    """Return (columns, rows, component bytes, column bytes, element bytes) of one element.

    Matrix columns start on 4-byte boundaries (glTF 3.6.2.4), so a MAT3 of bytes is 12 bytes,
    not 9; vectors are tightly packed.
    """
    cols, rows = TYPE_SHAPES[type_name]
    size = COMPONENT_SIZES[component_type]
    col_bytes = rows * size if cols == 1 else -(-rows * size // 4) * 4
    return cols, rows, size, col_bytes, cols * col_bytes


def buffer_view_issues(root: dict, index: int) -> Issues:
    """Issues of bufferViews[index]: the view must lie inside its buffer."""
    view = root["bufferViews"][index]
    buffer_length = root["buffers"][view["buffer"]]["byteLength"]
    end = view.get("byteOffset", 0) + view["byteLength"]
    if end > buffer_length:
        return [(f"bufferViews[{index}]", f"ends at byte {end:,} but buffers[{view['buffer']}] has {buffer_length:,}")]
    return []


def accessor_issues(root: dict, index: int) -> Issues:
    """Issues of accessors[index] that the JSON alone shows: sizes against the bufferView, stride."""
    acc = root["accessors"][index]
    where = f"accessors[{index}]"
    ctype, count = acc["componentType"], acc["count"]
    _, _, _size, _, element = element_layout(ctype, acc["type"])
    issues: Issues = []
    if acc.get("normalized") and ctype not in NORMALIZED_SCALE:
        issues.append(
            (f"{where}.normalized", f"true is only allowed for 8- and 16-bit integers, not componentType {ctype}")
        )
    if "bufferView" in acc:
        view_index = acc["bufferView"]
        view = root["bufferViews"][view_index]
        stride = view.get("byteStride", element)
        offset = acc.get("byteOffset", 0)
        if stride < element:
            issues.append(
                (
                    f"bufferViews[{view_index}].byteStride",
                    f"{stride} is less than the {element}-byte elements of {where}",
                )
            )
        needed = offset + stride * (count - 1) + element
        if needed > view["byteLength"]:
            issues.append(
                (
                    where,
                    f"{count:,} elements of {element} bytes (stride {stride}, byteOffset {offset}) need {needed:,} bytes, "
                    f"but bufferViews[{view_index}] has {view['byteLength']:,}",
                )
            )
    elif acc.get("byteOffset", 0):
        issues.append((f"{where}.byteOffset", "given without a bufferView"))
    sparse = acc.get("sparse")
    if sparse is not None:
        n = sparse["count"]
        if n > count:
            issues.append((f"{where}.sparse.count", f"{n:,} is more than the accessor's count {count:,}"))
        for part, item in (
            ("indices", COMPONENT_SIZES[sparse["indices"]["componentType"]]),
            ("values", element),
        ):
            ref = sparse[part]
            view = root["bufferViews"][ref["bufferView"]]
            needed = ref.get("byteOffset", 0) + n * item
            if needed > view["byteLength"]:
                issues.append(
                    (
                        f"{where}.sparse.{part}",
                        f"needs {needed:,} bytes but bufferViews[{ref['bufferView']}] has {view['byteLength']:,}",
                    )
                )
    return issues


class AccessorReader:
    """Decode accessors of one document, each once (meshes and samplers share accessors).

    Parameters
    ----------
    root : the validated glTF object (``accessor_issues`` found nothing)
    buffers : the bytes of each buffer, at least ``byteLength`` long
    path : the file, for messages
    limits : max_accessor_bytes bounds each decoded array
    decoded : accessor index -> (count, components) values in the accessor's dtype that stand in for its
        bufferView (KHR_draco_mesh_compression); sparse and normalized still apply
    """

    def __init__(
        self, root: dict, buffers: list[bytes], path: str, limits: Limits, decoded: dict[int, np.ndarray] | None = None
    ) -> None:
        self._root = root
        self._decoded = decoded or {}
        self._buffers = buffers
        self._path = path
        self._limits = limits
        self._cache: dict[int, np.ndarray] = {}
        self._floats: dict[int, np.ndarray] = {}  # buffer index -> its bytes as little-endian float32

    def read(self, index: int) -> np.ndarray:
        """Return accessors[index] as a read-only (count, components) array.

        Floats and normalized integers come back as float32 (normalized values divided by
        127/255/32767/65535, signed ones clamped at -1); other integers keep their dtype.
        Matrices are flattened column-major, as stored.
        """
        if index not in self._cache:
            out = self._decode(index)
            out.flags.writeable = False
            self._cache[index] = out
        return self._cache[index]

    def read_flat(self, index: int) -> np.ndarray:
        """Return accessors[index]'s components in order, 1-D and read-only: ``read(index).reshape(-1)``.

        A tightly packed float accessor that is neither sparse nor stood in for (key times and values
        as exporters write them) is a view of its buffer, neither copied nor cached: a caller that
        joins many of them (``np.concatenate``) copies each value once. Its dtype is then
        little-endian float32, which is ``read``'s dtype on little-endian machines.
        """
        acc = self._root["accessors"][index]
        if acc["componentType"] == FLOAT and "bufferView" in acc and "sparse" not in acc and index not in self._decoded:
            width = TYPE_SIZES[acc["type"]]
            view = self._root["bufferViews"][acc["bufferView"]]
            start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
            if view.get("byteStride", 4 * width) == 4 * width and start % 4 == 0:
                count = acc["count"]
                check_limit(
                    self._limits,
                    "max_accessor_bytes",
                    count * width * 4,
                    self._path,
                    f"accessors[{index}]",
                    "decoded bytes",
                )
                buffer = view["buffer"]
                if buffer not in self._floats:
                    data = self._buffers[buffer]
                    floats = np.frombuffer(data, "<f4", len(data) // 4)
                    floats.flags.writeable = False  # a bytearray's view would be writeable
                    self._floats[buffer] = floats
                return self._floats[buffer][start // 4 : start // 4 + count * width]
        return self.read(index).reshape(-1)

    def _decode(self, index: int) -> np.ndarray:
        acc = self._root["accessors"][index]
        ctype, count, type_name = acc["componentType"], acc["count"], acc["type"]
        cols, rows, size, col_bytes, element = element_layout(ctype, type_name)
        dtype = np.dtype(COMPONENT_DTYPES[ctype])
        width = cols * rows
        check_limit(
            self._limits, "max_accessor_bytes", count * width * 4, self._path, f"accessors[{index}]", "decoded bytes"
        )
        if index in self._decoded:
            out = self._decoded[index].copy()
        elif "bufferView" in acc:
            view = self._root["bufferViews"][acc["bufferView"]]
            stride = view.get("byteStride", element)
            data = self._view_bytes(acc["bufferView"])
            raw = np.ndarray(
                (count, cols, rows),
                dtype,
                buffer=data,
                offset=acc.get("byteOffset", 0),
                strides=(stride, col_bytes, size),
            )
            out = np.array(raw.reshape(count, width), dtype=dtype.newbyteorder("="))
        else:
            out = np.zeros((count, width), dtype.newbyteorder("="))
        if "sparse" in acc:
            self._apply_sparse(index, acc, out, dtype, cols, rows, size, col_bytes, element)
        if acc.get("normalized") and ctype in NORMALIZED_SCALE:
            out = np.maximum(out.astype(np.float32) / np.float32(NORMALIZED_SCALE[ctype]), np.float32(-1.0))
        return out

    def _apply_sparse(self, index, acc, out, dtype, cols, rows, size, col_bytes, element) -> None:
        sparse = acc["sparse"]
        n = sparse["count"]
        ind, val = sparse["indices"], sparse["values"]
        positions = np.frombuffer(
            self._view_bytes(ind["bufferView"]),
            COMPONENT_DTYPES[ind["componentType"]],
            count=n,
            offset=ind.get("byteOffset", 0),
        )
        bad = positions >= acc["count"]
        if bad.any():
            raise GltfValidationError(
                self._path,
                [
                    (
                        f"accessors[{index}].sparse.indices",
                        f"{int(bad.sum())} of {n} indices are >= the accessor's count {acc['count']} (largest {int(positions.max())})",
                    )
                ],
            )
        raw = np.ndarray(
            (n, cols, rows),
            dtype,
            buffer=self._view_bytes(val["bufferView"]),
            offset=val.get("byteOffset", 0),
            strides=(element, col_bytes, size),
        )
        out[positions] = raw.reshape(n, cols * rows)

    def _view_bytes(self, view_index: int) -> memoryview:
        view = self._root["bufferViews"][view_index]
        start = view.get("byteOffset", 0)
        return memoryview(self._buffers[view["buffer"]])[start : start + view["byteLength"]]
