"""The part of the glTF 2.0 JSON schema skinrender relies on, checked field by field with JSON paths.

pygltflib and json accept anything; this module is what turns ``"count": "12"`` or a missing
``componentType`` into an issue such as ``accessors[3].componentType: required field is missing``.
Unknown fields, ``extras`` and the ``extensions`` skinrender does not implement are ignored, as the spec asks.

Two passes share one schema: ``conforms`` takes all the values at one place of the schema at once
(every accessor's ``count``, every node's ``translation``) and answers only "all sound?" with set,
min and max over them, so a valid file costs a few C loops per field instead of a Python call and
a JSON path per value; only when it says no does ``check`` walk the file value by value for the
messages. ``conforms`` may say no to a sound value (then ``check`` finds nothing), never yes to an
unsound one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import chain, repeat
from operator import itemgetter
from typing import Protocol

__all__ = ["Issues", "check_schema"]

Issues = list[tuple[str, str]]


def _show(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _finite(value: float) -> bool:
    try:
        return math.isfinite(value)
    except OverflowError:  # an integer beyond any float
        return False


def _only(values: list, *kinds: type) -> bool:
    """Whether every value is exactly of one of ``kinds`` (no subclass: ``True`` is no ``int`` here)."""
    return set(map(type, values)) <= set(kinds)


def _given(objects: list[dict], name: str) -> list:
    """The values of field ``name`` in the objects that have it: one C loop when all of them do."""
    if objects and name in objects[0]:
        try:
            return list(map(itemgetter(name), objects))
        except KeyError:
            pass
    return [obj[name] for obj in objects if name in obj]


class Spec(Protocol):
    """What every field type below provides."""

    def check(self, value: object, path: str, root: dict, issues: Issues) -> None:
        """Append the (json_path, message) issues of ``value``, found at ``path``, to ``issues``."""

    def conforms(self, values: list, root: dict) -> bool:
        """Whether ``check`` finds no issue in any of ``values`` (False may still mean none)."""


@dataclass(frozen=True)
class Int:
    lo: int | None = None
    hi: int | None = None
    enum: tuple[int, ...] | None = None

    def check(self, value, path: str, root: dict, issues: Issues) -> None:
        if not isinstance(value, int) or isinstance(value, bool):
            issues.append((path, f"expected an integer, got {_show(value)}"))
        elif self.enum is not None and value not in self.enum:
            issues.append((path, f"{value} is not one of {', '.join(map(str, self.enum))}"))
        elif (self.lo is not None and value < self.lo) or (self.hi is not None and value > self.hi):
            bounds = f">= {self.lo}" if self.hi is None else f"in [{self.lo}, {self.hi}]"
            issues.append((path, f"{value} must be {bounds}"))

    def conforms(self, values: list, root: dict) -> bool:
        if not values:
            return True
        if not _only(values, int):
            return False
        return (
            (self.enum is None or set(values) <= set(self.enum))
            and (self.lo is None or min(values) >= self.lo)
            and (self.hi is None or max(values) <= self.hi)
        )


@dataclass(frozen=True)
class Num:
    """A finite number, at least ``lo`` when given (or one of the ``also`` values)."""

    lo: float | None = None
    also: tuple[float, ...] = ()

    def check(self, value, path: str, root: dict, issues: Issues) -> None:
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not _finite(value):
            issues.append((path, f"expected a finite number, got {_show(value)}"))
        elif self.lo is not None and value < self.lo and value not in self.also:
            extra = "".join(f" or exactly {a:g}" for a in self.also)
            issues.append((path, f"{value:g} must be >= {self.lo:g}{extra}"))

    def conforms(self, values: list, root: dict) -> bool:
        if not values:
            return True
        if not _only(values, float, int):
            return False
        if not all(map(_finite, values)):
            return False
        lo, also = self.lo, self.also
        return lo is None or min(values) >= lo or all(value >= lo or value in also for value in values)


@dataclass(frozen=True)
class Str:
    enum: tuple[str, ...] | None = None

    def check(self, value, path: str, root: dict, issues: Issues) -> None:
        if not isinstance(value, str):
            issues.append((path, f"expected a string, got {_show(value)}"))
        elif self.enum is not None and value not in self.enum:
            issues.append((path, f"{_show(value)} is not one of {', '.join(self.enum)}"))

    def conforms(self, values: list, root: dict) -> bool:
        return _only(values, str) and (self.enum is None or set(values) <= set(self.enum))


@dataclass(frozen=True)
class Bool:
    def check(self, value, path: str, root: dict, issues: Issues) -> None:
        if not isinstance(value, bool):
            issues.append((path, f"expected true or false, got {_show(value)}"))

    def conforms(self, values: list, root: dict) -> bool:
        return _only(values, bool)


@dataclass(frozen=True)
class Ref:
    """An index into a top-level array such as ``accessors``."""

    collection: str

    def check(self, value, path: str, root: dict, issues: Issues) -> None:
        if not isinstance(value, int) or isinstance(value, bool):
            issues.append((path, f"expected an index into {self.collection}, got {_show(value)}"))
            return
        count = self.count(root)
        if not 0 <= value < count:
            issues.append((path, f"index {value} out of range (the file has {count} {self.collection})"))

    def conforms(self, values: list, root: dict) -> bool:
        return not values or (_only(values, int) and min(values) >= 0 and max(values) < self.count(root))

    def count(self, root: dict) -> int:
        """How many items the indices may point into (0 when the collection is missing or not an array)."""
        items = root.get(self.collection)
        return len(items) if isinstance(items, list) else 0


@dataclass(frozen=True)
class Arr:
    item: Spec
    length: int | None = None
    min_len: int = 0

    def check(self, value, path: str, root: dict, issues: Issues) -> None:
        if not isinstance(value, list):
            issues.append((path, f"expected an array, got {_show(value)}"))
        elif self.length is not None and len(value) != self.length:
            issues.append((path, f"expected {self.length} items, got {len(value)}"))
        elif len(value) < self.min_len:
            issues.append((path, f"expected at least {self.min_len} item(s), got {len(value)}"))
        else:
            for i, item in enumerate(value):
                self.item.check(item, f"{path}[{i}]", root, issues)

    def conforms(self, values: list, root: dict) -> bool:
        if not values:
            return True
        if not _only(values, list):
            return False
        lengths = set(map(len, values))
        if (self.length is not None and lengths != {self.length}) or min(lengths) < self.min_len:
            return False
        return self.item.conforms(list(chain.from_iterable(values)), root)


@dataclass(frozen=True)
class Map:
    """A JSON object with free keys, e.g. ``attributes``."""

    value: Spec

    def check(self, value, path: str, root: dict, issues: Issues) -> None:
        if not isinstance(value, dict):
            issues.append((path, f"expected an object, got {_show(value)}"))
            return
        for key, item in value.items():
            self.value.check(item, f"{path}.{key}", root, issues)

    def conforms(self, values: list, root: dict) -> bool:
        return _only(values, dict) and self.value.conforms(list(chain.from_iterable(map(dict.values, values))), root)


@dataclass(frozen=True)
class Obj:
    fields: dict[str, Spec] = field(default_factory=dict)
    required: tuple[str, ...] = ()

    def check(self, value, path: str, root: dict, issues: Issues) -> None:
        if not isinstance(value, dict):
            issues.append((path or "(root)", f"expected an object, got {_show(value)}"))
            return
        prefix = f"{path}." if path else ""
        for name in self.required:
            if name not in value:
                issues.append((f"{prefix}{name}", "required field is missing"))
        for name, spec in self.fields.items():
            if name in value:
                spec.check(value[name], f"{prefix}{name}", root, issues)

    def conforms(self, values: list, root: dict) -> bool:
        if not _only(values, dict):
            return False
        for name in self.required:  # those of fields are found missing below, as their values are read
            if name not in self.fields and not all(map(dict.__contains__, values, repeat(name))):
                return False
        for name, spec in self.fields.items():
            given = _given(values, name)
            if len(given) < len(values) and name in self.required:
                return False
            if given and not spec.conforms(given, root):
                return False
        return True


COMPONENT_TYPES = (5120, 5121, 5122, 5123, 5125, 5126)
ACCESSOR_TYPES = ("SCALAR", "VEC2", "VEC3", "VEC4", "MAT2", "MAT3", "MAT4")
NAME = {"name": Str()}
TEXTURE_TRANSFORM = Obj({"offset": Arr(Num(), 2), "rotation": Num(), "scale": Arr(Num(), 2), "texCoord": Int(0)})
TEXTURE_INFO = Obj(
    {
        "index": Ref("textures"),
        "texCoord": Int(0),
        "scale": Num(),
        "strength": Num(),
        "extensions": Obj({"KHR_texture_transform": TEXTURE_TRANSFORM}),
    },
    ("index",),
)
# The material extensions skinrender implements (others are ignored, as the spec asks).
MATERIAL_EXTENSIONS = Obj(
    {
        "KHR_materials_emissive_strength": Obj({"emissiveStrength": Num(lo=0.0)}),
        "KHR_materials_ior": Obj({"ior": Num(lo=1.0, also=(0.0,))}),  # the extension's schema
        "KHR_materials_specular": Obj(
            {
                "specularFactor": Num(lo=0.0),
                "specularTexture": TEXTURE_INFO,
                "specularColorFactor": Arr(Num(lo=0.0), 3),
                "specularColorTexture": TEXTURE_INFO,
            }
        ),
    }
)
# KHR_lights_punctual: the bounds that need more than a lower one (range > 0, colour <= 1, the
# cone angles, the node's index into these lights) are checked by build_lights.light_issues.
LIGHT = Obj(
    {
        "type": Str(),  # the extension allows types it does not define yet: build_lights skips them
        "color": Arr(Num(lo=0.0), 3),
        "intensity": Num(lo=0.0),
        "range": Num(),
        "spot": Obj({"innerConeAngle": Num(lo=0.0), "outerConeAngle": Num()}),
        **NAME,
    },
    ("type",),
)
WRAP_MODES = (33071, 33648, 10497)  # CLAMP_TO_EDGE, MIRRORED_REPEAT, REPEAT
MAG_FILTERS = (9728, 9729)  # NEAREST, LINEAR
MIN_FILTERS = (9728, 9729, 9984, 9985, 9986, 9987)  # ... and the four MIPMAP combinations
SPARSE = Obj(
    {
        "count": Int(1),
        "indices": Obj(
            {"bufferView": Ref("bufferViews"), "byteOffset": Int(0), "componentType": Int(enum=(5121, 5123, 5125))},
            ("bufferView", "componentType"),
        ),
        "values": Obj({"bufferView": Ref("bufferViews"), "byteOffset": Int(0)}, ("bufferView",)),
    },
    ("count", "indices", "values"),
)
PRIMITIVE = Obj(
    {
        "attributes": Map(Ref("accessors")),
        "indices": Ref("accessors"),
        "material": Ref("materials"),
        "mode": Int(enum=(0, 1, 2, 3, 4, 5, 6)),
        "targets": Arr(Map(Ref("accessors"))),
    },
    ("attributes",),
)
PBR = Obj(
    {
        "baseColorFactor": Arr(Num(), 4),
        "baseColorTexture": TEXTURE_INFO,
        "metallicFactor": Num(),
        "roughnessFactor": Num(),
        "metallicRoughnessTexture": TEXTURE_INFO,
    }
)
GLTF = Obj(
    {
        "asset": Obj({"version": Str(), "generator": Str(), "minVersion": Str()}, ("version",)),
        "extensionsUsed": Arr(Str()),
        "extensionsRequired": Arr(Str()),
        "scene": Ref("scenes"),
        "extensions": Obj({"KHR_lights_punctual": Obj({"lights": Arr(LIGHT)}, ("lights",))}),
        "scenes": Arr(Obj({"nodes": Arr(Ref("nodes")), **NAME})),
        "nodes": Arr(
            Obj(
                {
                    "children": Arr(Ref("nodes")),
                    "mesh": Ref("meshes"),
                    "skin": Ref("skins"),
                    "matrix": Arr(Num(), 16),
                    "translation": Arr(Num(), 3),
                    "rotation": Arr(Num(), 4),
                    "scale": Arr(Num(), 3),
                    "weights": Arr(Num()),
                    "extensions": Obj({"KHR_lights_punctual": Obj({"light": Int(0)}, ("light",))}),
                    **NAME,
                }
            )
        ),
        "meshes": Arr(Obj({"primitives": Arr(PRIMITIVE, min_len=1), "weights": Arr(Num()), **NAME}, ("primitives",))),
        "skins": Arr(
            Obj(
                {
                    "joints": Arr(Ref("nodes"), min_len=1),
                    "inverseBindMatrices": Ref("accessors"),
                    "skeleton": Ref("nodes"),
                    **NAME,
                },
                ("joints",),
            )
        ),
        "accessors": Arr(
            Obj(
                {
                    "bufferView": Ref("bufferViews"),
                    "byteOffset": Int(0),
                    "componentType": Int(enum=COMPONENT_TYPES),
                    "normalized": Bool(),
                    "count": Int(1),
                    "type": Str(ACCESSOR_TYPES),
                    "sparse": SPARSE,
                    **NAME,
                },
                ("componentType", "count", "type"),
            )
        ),
        "bufferViews": Arr(
            Obj(
                {
                    "buffer": Ref("buffers"),
                    "byteOffset": Int(0),
                    "byteLength": Int(1),
                    "byteStride": Int(4, 252),
                    **NAME,
                },
                ("buffer", "byteLength"),
            )
        ),
        "buffers": Arr(Obj({"uri": Str(), "byteLength": Int(1), **NAME}, ("byteLength",))),
        "images": Arr(Obj({"uri": Str(), "bufferView": Ref("bufferViews"), "mimeType": Str(), **NAME})),
        "samplers": Arr(
            Obj(
                {
                    "magFilter": Int(enum=MAG_FILTERS),
                    "minFilter": Int(enum=MIN_FILTERS),
                    "wrapS": Int(enum=WRAP_MODES),
                    "wrapT": Int(enum=WRAP_MODES),
                    **NAME,
                }
            )
        ),
        "textures": Arr(Obj({"source": Ref("images"), "sampler": Ref("samplers"), **NAME})),
        "materials": Arr(
            Obj(
                {
                    "pbrMetallicRoughness": PBR,
                    "normalTexture": TEXTURE_INFO,
                    "occlusionTexture": TEXTURE_INFO,
                    "emissiveTexture": TEXTURE_INFO,
                    "emissiveFactor": Arr(Num(), 3),
                    "alphaMode": Str(("OPAQUE", "MASK", "BLEND")),
                    "alphaCutoff": Num(),
                    "doubleSided": Bool(),
                    "extensions": MATERIAL_EXTENSIONS,
                    **NAME,
                }
            )
        ),
        "animations": Arr(
            Obj(
                {
                    "channels": Arr(
                        Obj(
                            {
                                "sampler": Int(0),
                                "target": Obj(
                                    {
                                        "node": Ref("nodes"),
                                        "path": Str(("translation", "rotation", "scale", "weights")),
                                    },
                                    ("node", "path"),
                                ),
                            },
                            ("sampler", "target"),
                        )
                    ),
                    "samplers": Arr(
                        Obj(
                            {
                                "input": Ref("accessors"),
                                "output": Ref("accessors"),
                                "interpolation": Str(("LINEAR", "STEP", "CUBICSPLINE")),
                            },
                            ("input", "output"),
                        )
                    ),
                    **NAME,
                },
                ("channels", "samplers"),
            )
        ),
    },
    ("asset",),
)


def check_schema(root: dict) -> Issues:
    """Return the (json_path, message) issues of the glTF object ``root``; empty when it conforms."""
    issues: Issues = []
    if not GLTF.conforms([root], root):
        GLTF.check(root, "", root, issues)
    return issues
