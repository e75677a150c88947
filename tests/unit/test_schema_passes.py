"""check_schema's two passes: valid files are accepted by the fast ``conforms`` pass alone, and a
file with anything wrong gets exactly the issues of the value-by-value ``check`` pass.

``full_document()`` is a hand-written valid glTF object that uses every part of the schema (JSON
only: check_schema never reads buffers). Each case of MUTATIONS breaks one thing in it and lists
the issues, written out by hand; the property test breaks documents at random places and compares
check_schema with the detailed pass, exceptions included.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fixtures import builders
from fixtures.lights import lit_panel
from skinrender.gltf import Limits, schema
from skinrender.gltf.document import read_document
from skinrender.gltf.schema import check_schema

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"
MODELS = Path(__file__).resolve().parents[3] / "shared" / "models"
MODEL_FILES = sorted(p for p in MODELS.rglob("*") if p.suffix in (".glb", ".gltf")) if MODELS.is_dir() else []
ACCESSOR_TYPES = "SCALAR, VEC2, VEC3, VEC4, MAT2, MAT3, MAT4"


def full_document() -> dict:
    """Valid against the whole schema: every collection, extension and optional field skinrender checks."""
    view = {"buffer": 0, "byteLength": 48}
    return {
        "asset": {"version": "2.0", "generator": "by hand", "minVersion": "2.0", "extras": {"x": [1]}},
        "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_ior", "KHR_texture_transform"],
        "extensionsRequired": ["KHR_lights_punctual"],
        "scene": 0,
        "extensions": {
            "KHR_lights_punctual": {
                "lights": [
                    {
                        "type": "spot",
                        "color": [1, 0.5, 0],
                        "intensity": 2,
                        "range": 10.0,
                        "spot": {"innerConeAngle": 0.1, "outerConeAngle": 0.7},
                        "name": "key",
                    },
                    {"type": "directional"},
                ]
            },
            "EXT_unknown": {"anything": "goes"},
        },
        "scenes": [{"nodes": [0, 1], "name": "main"}, {}],
        "nodes": [
            {"children": [2], "mesh": 0, "skin": 0, "name": "body", "weights": [0.5]},
            {
                "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1],
                "extensions": {"KHR_lights_punctual": {"light": 0}},
            },
            {"translation": [0, 1, 0], "rotation": [0, 0, 0, 1], "scale": [1, 1, 1], "camera": "ignored"},
        ],
        "meshes": [
            {
                "primitives": [
                    {
                        "attributes": {"POSITION": 0, "JOINTS_0": 1, "WEIGHTS_0": 2},
                        "indices": 3,
                        "material": 0,
                        "mode": 4,
                        "targets": [{"POSITION": 4}],
                    }
                ],
                "weights": [0.0],
                "name": "mesh",
            }
        ],
        "skins": [{"joints": [2], "inverseBindMatrices": 5, "skeleton": 2, "name": "skin"}],
        "accessors": [
            {"bufferView": 0, "byteOffset": 0, "componentType": 5126, "count": 3, "type": "VEC3", "name": "p"},
            {"bufferView": 1, "componentType": 5121, "count": 3, "type": "VEC4"},
            {"bufferView": 2, "componentType": 5126, "normalized": False, "count": 3, "type": "VEC4"},
            {"bufferView": 3, "componentType": 5123, "count": 3, "type": "SCALAR"},
            {
                "componentType": 5126,
                "count": 3,
                "type": "VEC3",
                "sparse": {
                    "count": 1,
                    "indices": {"bufferView": 4, "byteOffset": 0, "componentType": 5125},
                    "values": {"bufferView": 4, "byteOffset": 4},
                },
            },
            {"bufferView": 5, "componentType": 5126, "count": 1, "type": "MAT4"},
            {"bufferView": 6, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0], "max": [1]},
            {"bufferView": 6, "byteOffset": 8, "componentType": 5126, "count": 2, "type": "VEC3"},
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36, "byteStride": 12, "name": "v"},
            *(dict(view, byteOffset=48 * i) for i in range(1, 7)),
        ],
        "buffers": [{"uri": "data.bin", "byteLength": 400, "name": "b"}],
        "images": [{"uri": "a.png", "name": "i"}, {"bufferView": 6, "mimeType": "image/png"}],
        "samplers": [{"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 33071, "name": "s"}],
        "textures": [{"source": 0, "sampler": 0, "name": "t"}, {"source": 1}],
        "materials": [
            {
                "pbrMetallicRoughness": {
                    "baseColorFactor": [1, 1, 1, 1],
                    "baseColorTexture": {
                        "index": 0,
                        "texCoord": 0,
                        "extensions": {
                            "KHR_texture_transform": {
                                "offset": [0, 0.5],
                                "rotation": 0.5,
                                "scale": [2, 2],
                                "texCoord": 1,
                            }
                        },
                    },
                    "metallicFactor": 0,
                    "roughnessFactor": 0.5,
                    "metallicRoughnessTexture": {"index": 1},
                },
                "normalTexture": {"index": 0, "scale": 1.0},
                "occlusionTexture": {"index": 1, "strength": 0.5},
                "emissiveTexture": {"index": 0},
                "emissiveFactor": [0, 0, 0],
                "alphaMode": "MASK",
                "alphaCutoff": 0.5,
                "doubleSided": True,
                "extensions": {
                    "KHR_materials_emissive_strength": {"emissiveStrength": 2},
                    "KHR_materials_ior": {"ior": 1.5},
                    "KHR_materials_specular": {
                        "specularFactor": 1,
                        "specularTexture": {"index": 0},
                        "specularColorFactor": [1, 1, 1],
                        "specularColorTexture": {"index": 1},
                    },
                    "KHR_materials_unlit": {},
                },
                "name": "mat",
            },
            {"extensions": {"KHR_materials_ior": {"ior": 0}}},  # 0 is allowed besides >= 1
        ],
        "animations": [
            {
                "channels": [
                    {"sampler": 0, "target": {"node": 2, "path": "translation"}},
                    {"sampler": 0, "target": {"node": 0, "path": "weights"}},
                ],
                "samplers": [{"input": 6, "output": 7, "interpolation": "LINEAR"}],
                "name": "move",
            }
        ],
    }


def at(doc: dict, *keys):
    for key in keys:
        doc = doc[key]
    return doc


def setting(*path, value):
    def edit(doc):
        at(doc, *path[:-1])[path[-1]] = value

    return edit


def deleting(*path):
    def edit(doc):
        del at(doc, *path[:-1])[path[-1]]

    return edit


def both(*edits):
    def edit(doc):
        for one in edits:
            one(doc)

    return edit


def nested(depth: int) -> list:
    value: list = []
    for _ in range(depth):
        value = [value]
    return value


LIGHT = ("nodes", 1, "extensions", "KHR_lights_punctual", "light")
TRANSFORM = ("materials", 0, "pbrMetallicRoughness", "baseColorTexture", "extensions", "KHR_texture_transform")
MUTATIONS = {
    "string count": (
        setting("accessors", 6, "count", value="2"),
        [("accessors[6].count", "expected an integer, got '2'")],
    ),
    "missing componentType": (
        deleting("accessors", 1, "componentType"),
        [("accessors[1].componentType", "required field is missing")],
    ),
    "bool is no integer": (
        setting("accessors", 0, "count", value=True),
        [("accessors[0].count", "expected an integer, got True")],
    ),
    "bool is no number": (
        setting("materials", 0, "pbrMetallicRoughness", "metallicFactor", value=False),
        [("materials[0].pbrMetallicRoughness.metallicFactor", "expected a finite number, got False")],
    ),
    "bool is no index": (
        setting("nodes", 0, "mesh", value=False),
        [("nodes[0].mesh", "expected an index into meshes, got False")],
    ),
    "componentType not in enum": (
        setting("accessors", 0, "componentType", value=5124),
        [("accessors[0].componentType", "5124 is not one of 5120, 5121, 5122, 5123, 5125, 5126")],
    ),
    "count below 1": (setting("accessors", 0, "count", value=0), [("accessors[0].count", "0 must be >= 1")]),
    "byteStride out of bounds": (
        setting("bufferViews", 0, "byteStride", value=2),
        [("bufferViews[0].byteStride", "2 must be in [4, 252]")],
    ),
    "byteStride above its bound": (
        setting("bufferViews", 0, "byteStride", value=256),
        [("bufferViews[0].byteStride", "256 must be in [4, 252]")],
    ),
    "short translation": (
        setting("nodes", 2, "translation", value=[0, 1]),
        [("nodes[2].translation", "expected 3 items, got 2")],
    ),
    "NaN in a rotation": (
        setting("nodes", 2, "rotation", value=[0, 0, 0, math.nan]),
        [("nodes[2].rotation[3]", "expected a finite number, got nan")],
    ),
    "infinite weight": (
        setting("nodes", 0, "weights", value=[math.inf]),
        [("nodes[0].weights[0]", "expected a finite number, got inf")],
    ),
    "child out of range": (
        setting("nodes", 0, "children", value=[3]),
        [("nodes[0].children[0]", "index 3 out of range (the file has 3 nodes)")],
    ),
    "float index": (
        setting("nodes", 0, "mesh", value=0.0),
        [("nodes[0].mesh", "expected an index into meshes, got 0.0")],
    ),
    "unknown channel path": (
        setting("animations", 0, "channels", 0, "target", "path", value="color"),
        [
            (
                "animations[0].channels[0].target.path",
                "'color' is not one of translation, rotation, scale, weights",
            )
        ],
    ),
    "number for a name": (setting("nodes", 0, "name", value=3), [("nodes[0].name", "expected a string, got 3")]),
    "null interpolation": (
        setting("animations", 0, "samplers", 0, "interpolation", value=None),
        [("animations[0].samplers[0].interpolation", "expected a string, got None")],
    ),
    "integer for a bool": (
        setting("materials", 0, "doubleSided", value=1),
        [("materials[0].doubleSided", "expected true or false, got 1")],
    ),
    "ior between 0 and 1": (
        setting("materials", 1, "extensions", "KHR_materials_ior", "ior", value=0.5),
        [("materials[1].extensions.KHR_materials_ior.ior", "0.5 must be >= 1 or exactly 0")],
    ),
    "negative emissive strength": (
        setting("materials", 0, "extensions", "KHR_materials_emissive_strength", "emissiveStrength", value=-1),
        [("materials[0].extensions.KHR_materials_emissive_strength.emissiveStrength", "-1 must be >= 0")],
    ),
    "no primitives": (
        setting("meshes", 0, "primitives", value=[]),
        [("meshes[0].primitives", "expected at least 1 item(s), got 0")],
    ),
    "attributes not an object": (
        setting("meshes", 0, "primitives", 0, "attributes", value=[0]),
        [("meshes[0].primitives[0].attributes", "expected an object, got [0]")],
    ),
    "negative attribute index": (
        setting("meshes", 0, "primitives", 0, "attributes", "NORMAL", value=-1),
        [("meshes[0].primitives[0].attributes.NORMAL", "index -1 out of range (the file has 8 accessors)")],
    ),
    "no asset": (
        deleting(
            "asset",
        ),
        [("asset", "required field is missing")],
    ),
    "light without type": (
        deleting("extensions", "KHR_lights_punctual", "lights", 1, "type"),
        [("extensions.KHR_lights_punctual.lights[1].type", "required field is missing")],
    ),
    "negative light index": (
        setting(*LIGHT, value=-1),
        [("nodes[1].extensions.KHR_lights_punctual.light", "-1 must be >= 0")],
    ),
    "sparse float indices": (
        setting("accessors", 4, "sparse", "indices", "componentType", value=5126),
        [("accessors[4].sparse.indices.componentType", "5126 is not one of 5121, 5123, 5125")],
    ),
    "texture transform offset string": (
        setting(*TRANSFORM, "offset", value=[0, "1"]),
        [
            (
                "materials[0].pbrMetallicRoughness.baseColorTexture.extensions.KHR_texture_transform.offset[1]",
                "expected a finite number, got '1'",
            )
        ],
    ),
    "sampler index into a missing collection": (
        deleting(
            "samplers",
        ),
        [("textures[0].sampler", "index 0 out of range (the file has 0 samplers)")],
    ),
    "long value abridged": (
        setting("accessors", 0, "type", value="X" * 50),
        [("accessors[0].type", "'" + "X" * 36 + f"... is not one of {ACCESSOR_TYPES}")],
    ),
    "one bad value at the end of a huge array": (
        setting("nodes", 0, "weights", value=[0.5] * 100_000 + ["x"]),
        [("nodes[0].weights[100000]", "expected a finite number, got 'x'")],
    ),
    "deep nesting where a vector belongs": (
        setting("nodes", 2, "scale", value=nested(500)),
        [("nodes[2].scale", "expected 3 items, got 1")],
    ),
    "two issues in one accessor: required ones first": (
        both(deleting("accessors", 2, "count"), setting("accessors", 2, "type", value="VEC5")),
        [
            ("accessors[2].count", "required field is missing"),
            ("accessors[2].type", f"'VEC5' is not one of {ACCESSOR_TYPES}"),
        ],
    ),
    "issues in schema order, not file order": (
        both(setting("bufferViews", 1, "byteLength", value=0), setting("scene", value=2)),
        [("scene", "index 2 out of range (the file has 2 scenes)"), ("bufferViews[1].byteLength", "0 must be >= 1")],
    ),
    "nodes not an array: every reference to them too": (
        setting("nodes", value={}),
        [
            ("scenes[0].nodes[0]", "index 0 out of range (the file has 0 nodes)"),
            ("scenes[0].nodes[1]", "index 1 out of range (the file has 0 nodes)"),
            ("nodes", "expected an array, got {}"),
            ("skins[0].joints[0]", "index 2 out of range (the file has 0 nodes)"),
            ("skins[0].skeleton", "index 2 out of range (the file has 0 nodes)"),
            ("animations[0].channels[0].target.node", "index 2 out of range (the file has 0 nodes)"),
            ("animations[0].channels[1].target.node", "index 0 out of range (the file has 0 nodes)"),
        ],
    ),
}


def test_the_full_document_is_valid_and_takes_the_fast_pass():
    doc = full_document()
    assert schema.GLTF.conforms([doc], doc)
    assert check_schema(doc) == []


@pytest.mark.parametrize("case", MUTATIONS)
def test_a_broken_document_gets_the_issues_written_out(case):
    edit, expected = MUTATIONS[case]
    doc = full_document()
    edit(doc)
    assert not schema.GLTF.conforms([doc], doc)
    assert check_schema(doc) == expected


def test_unknown_fields_and_deep_extras_are_ignored_by_both_passes():
    doc = full_document()
    doc["extras"] = nested(500)
    doc["nodes"][0]["extras"] = {"deep": nested(400)}
    doc["accessors"][0]["unknownField"] = "x"
    doc["materials"][0]["extensions"]["EXT_unknown"] = {"ior": "not a number"}
    assert schema.GLTF.conforms([doc], doc)
    issues: list = []
    schema.GLTF.check(doc, "", doc, issues)
    assert issues == check_schema(doc) == []


def _valid_documents() -> dict[str, dict]:
    docs = {"full": full_document()}
    for name in ("two_bone_strip", "morph_target", "sparse_accessor", "cubic_spline", "strided_data", "matrix_chain"):
        docs[name] = builders.as_dict(getattr(builders, name)())
    docs["lit_panel"] = lit_panel(
        [{"type": "point", "color": [1, 1, 1], "intensity": 3.0}], [{"light": 0, "translation": [0, 0, 2]}]
    )[0]
    for path in sorted((FIXTURES / "compressed").glob("*.glb")):
        docs[path.name] = read_document(path, Limits()).json
    return docs


VALID = _valid_documents()


def _no_detailed_pass(self, value, path, root, issues):
    raise AssertionError(f"the value-by-value pass ran on a valid document (at {path or '(root)'})")


@pytest.mark.parametrize("name", VALID)
def test_valid_fixtures_never_run_the_detailed_pass(monkeypatch, name):
    monkeypatch.setattr(schema.Obj, "check", _no_detailed_pass)
    assert check_schema(VALID[name]) == []


@pytest.mark.models
@pytest.mark.skipif(not MODELS.is_dir(), reason=f"real-world models not present at {MODELS}")
@pytest.mark.parametrize("path", MODEL_FILES, ids=lambda p: p.name)
def test_real_world_models_never_run_the_detailed_pass(monkeypatch, path):
    doc = read_document(path, Limits()).json
    monkeypatch.setattr(schema.Obj, "check", _no_detailed_pass)
    assert check_schema(doc) == []


# Any JSON value, with the odd ones: non-finite floats, integers no float can hold, nesting.
SCALARS = st.one_of(
    st.sampled_from([0, 1, -1, 0.5, "VEC3", "rotation", "", True, None, 10**400]),
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=4),
)
JSON_VALUES = st.recursive(
    SCALARS,
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=3), inner, max_size=3),
    max_leaves=10,
)


def near_misses(value) -> list:
    """Values close to ``value`` that may or may not still be valid where it is: one off, another
    type of the same number or text, an item more or fewer, a flipped bool."""
    if isinstance(value, bool):
        return [not value, int(value), None]
    if isinstance(value, int):
        as_float = [float(value)] if abs(value) < 2**1023 else []  # 10**400 itself has no float
        return [value + 1, value - 1, -1, 0, *as_float, str(value), True, 10**400, 5124, 252, 256]
    if isinstance(value, float):
        return [-value, 0.0, math.nan, math.inf, -math.inf, int(value), str(value), False]
    if isinstance(value, str):
        return [value + "X", value[:-1], "", 1, None]
    if isinstance(value, list):
        return [[], value[:-1], value + value[:1], [value], {}]
    return [{}, [], dict(value, extra=1)]


def _places(value):
    """Every (container, key) in a JSON value, depth first."""
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for key, item in items:
        yield value, key
        yield from _places(item)


def _outcome(run):
    try:
        return "issues", run()
    except Exception as exc:  # the exception itself is what is compared
        return "raised", type(exc), str(exc)


def _detailed(doc):
    issues: list = []
    schema.GLTF.check(doc, "", doc, issues)
    return issues


@settings(
    max_examples=300, deadline=None, derandomize=True, database=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(data=st.data(), name=st.sampled_from(sorted(VALID)))
def test_random_damage_gets_the_issues_of_the_detailed_pass(data, name):
    doc = copy.deepcopy(VALID[name])
    for _ in range(data.draw(st.integers(1, 3), label="edits")):
        places = list(_places(doc))
        fields = [place for place in places if isinstance(place[0], dict)]  # most list items are unchecked numbers
        container, key = data.draw(st.sampled_from(fields) | st.sampled_from(places), label="place")
        action = data.draw(st.sampled_from(["replace", "delete", "add"]), label="action")
        if action == "replace":
            container[key] = data.draw(st.sampled_from(near_misses(container[key])) | JSON_VALUES, label="value")
        elif action == "delete":
            del container[key]
        elif isinstance(container, list):
            container.insert(key, data.draw(JSON_VALUES, label="value"))
        else:
            container[data.draw(st.text(max_size=8), label="new key")] = data.draw(JSON_VALUES, label="value")
    expected = _outcome(lambda: _detailed(doc))
    assert _outcome(lambda: check_schema(doc)) == expected
    if _outcome(lambda: schema.GLTF.conforms([doc], doc)) == ("issues", True):
        assert expected == ("issues", [])


def test_a_required_field_without_a_type_is_required_by_both_passes():
    spec = schema.Obj({"a": schema.Int()}, ("a", "b"))
    for value, expected in [
        ({"a": 1, "b": None}, []),
        ({"a": 1}, [("x.b", "required field is missing")]),
        ({"b": 1}, [("x.a", "required field is missing")]),
    ]:
        issues: list = []
        spec.check(value, "x", {}, issues)
        assert issues == expected
        assert spec.conforms([value], {}) is (expected == [])
