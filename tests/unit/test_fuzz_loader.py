"""Fuzz the loader: mutated GLB bytes and mutated JSON fields must only ever raise SkinrenderError.

Anything else (IndexError, KeyError, numpy warnings, MemoryError, ...) is a loader bug. Derandomized
and bounded so the run is reproducible and takes a few seconds.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fixtures import builders
from skinrender.errors import SkinrenderError
from skinrender.gltf import Limits, load_asset
from skinrender.gltf.document import read_document

FUZZ = settings(
    max_examples=150,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
# Small limits keep a mutated count from making a valid-looking file that takes seconds to decode.
LIMITS = Limits(max_accessor_bytes=16 * 1024**2, max_vertices=100_000, max_keyframes=100_000, max_nodes=10_000)


def _fixture(name):
    gltf = getattr(builders, name)()
    return builders.as_dict(gltf), gltf.binary_blob()


def _compressed(name):
    doc = read_document(Path(__file__).resolve().parents[1] / "fixtures" / "compressed" / f"{name}.glb", Limits())
    return doc.json, doc.bin


SOURCES = {
    name: _fixture(name)
    for name in ("two_bone_strip", "morph_target", "sparse_accessor", "cubic_spline", "strided_data")
}
# gltf-transform's Draco and meshopt (every codec and filter) outputs: the decoders are fuzzed too.
COMPRESSED = {
    name: _compressed(name)
    for name in ("strip_draco", "eight_draco", "morph_draco", "strip_meshopt", "tristrip_meshopt", "morph_meshopt")
}
SOURCES |= COMPRESSED


def load_or_our_error(data: bytes, suffix: str) -> None:
    fd, path = tempfile.mkstemp(suffix=suffix)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        load_asset(path, limits=LIMITS)
    except SkinrenderError:
        pass
    finally:
        os.unlink(path)


def corrupted(data, original: bytes) -> bytes:
    """Up to 8 bytes anywhere set to drawn values, then maybe cut short."""
    raw = bytearray(original)
    for _ in range(data.draw(st.integers(1, 8), label="edits")):
        at = data.draw(st.integers(0, len(raw) - 1), label="offset")
        raw[at] = data.draw(st.integers(0, 255), label="byte")
    if data.draw(st.booleans(), label="truncate"):
        raw = raw[: data.draw(st.integers(0, len(raw)), label="length")]
    return bytes(raw)


def json_paths(value, prefix=()):
    """Every (path tuple) inside a JSON value, containers included."""
    out = [prefix]
    if isinstance(value, dict):
        for key, item in value.items():
            out += json_paths(item, (*prefix, key))
    elif isinstance(value, list):
        for i, item in enumerate(value):
            out += json_paths(item, (*prefix, i))
    return out


JSON_VALUES = st.recursive(
    st.none()
    | st.booleans()
    | st.sampled_from([0, 1, -1, 2, 3, 7, 255, 2**31, 2**32 + 1, -(2**40), 5126, 5121, 5123, 5125])
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.sampled_from(["", "VEC4", "MAT4", "CUBICSPLINE", "weights", "../x", "data:,"]),
    lambda inner: (
        st.lists(inner, max_size=5)
        | st.dictionaries(st.sampled_from(["bufferView", "count", "index", "node", "uri"]), inner, max_size=3)
    ),
    max_leaves=8,
)


@FUZZ
@given(source=st.sampled_from(sorted(SOURCES)), data=st.data())
def test_mutated_json_fields(source, data):
    doc, blob = SOURCES[source]
    doc = json.loads(json.dumps(doc))
    for _ in range(data.draw(st.integers(1, 3), label="edits")):
        paths = [p for p in json_paths(doc) if p]
        path = data.draw(st.sampled_from(paths), label="path")
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        if data.draw(st.booleans(), label="delete") and isinstance(parent, dict):
            del parent[path[-1]]
        else:
            parent[path[-1]] = data.draw(JSON_VALUES, label="value")
    text = json.dumps(doc).encode()  # NaN / Infinity are written as bare words, as a careless exporter would
    load_or_our_error(builders.glb_bytes(json.loads(text), blob), ".glb")


@FUZZ
@given(source=st.sampled_from(sorted(SOURCES)), data=st.data())
def test_mutated_glb_bytes(source, data):
    doc, blob = SOURCES[source]
    load_or_our_error(corrupted(data, builders.glb_bytes(doc, blob)), ".glb")


@FUZZ
@given(source=st.sampled_from(sorted(SOURCES)), data=st.data())
def test_mutated_binary_data(source, data):
    # Only the BIN chunk changes: the JSON stays valid, so the decoded arrays are what is fuzzed
    # (indices, joints, key times, NaNs, zero quaternions).
    doc, blob = SOURCES[source]
    raw = bytearray(blob)
    for _ in range(data.draw(st.integers(1, 16), label="edits")):
        at = data.draw(st.integers(0, len(raw) - 4), label="offset")
        raw[at : at + 4] = data.draw(
            st.sampled_from(
                [
                    b"\xff\xff\xff\xff",
                    b"\0\0\0\0",
                    b"\0\0\xc0\x7f",
                    b"\0\0\x80\x7f",
                    b"\x01\0\0\0",
                    b"\0\0\x80\xbf",
                    b"\x07\x07\x07\x07",
                ]
            ),
            label="word",
        )
    load_or_our_error(builders.glb_bytes(doc, bytes(raw)), ".glb")


def _compressed_ranges(doc: dict) -> list[tuple[int, int]]:
    """(start, end) in buffer 0 of every Draco stream and meshopt-compressed view."""
    out = []
    for view in doc["bufferViews"]:
        ext = view.get("extensions", {}).get("EXT_meshopt_compression")
        if ext:
            out.append((ext.get("byteOffset", 0), ext.get("byteOffset", 0) + ext["byteLength"]))
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            draco = prim.get("extensions", {}).get("KHR_draco_mesh_compression")
            if draco:
                view = doc["bufferViews"][draco["bufferView"]]
                out.append((view.get("byteOffset", 0), view.get("byteOffset", 0) + view["byteLength"]))
    return out


@FUZZ
@given(source=st.sampled_from(sorted(COMPRESSED)), data=st.data())
def test_mutated_compressed_streams(source, data):
    # Bytes changed only inside the Draco streams and meshopt views, so every example reaches a decoder.
    doc, blob = COMPRESSED[source]
    raw = bytearray(blob)
    ranges = _compressed_ranges(doc)
    assert ranges
    for _ in range(data.draw(st.integers(1, 8), label="edits")):
        start, end = data.draw(st.sampled_from(ranges), label="stream")
        raw[data.draw(st.integers(start, end - 1), label="offset")] = data.draw(st.integers(0, 255), label="byte")
    load_or_our_error(builders.glb_bytes(doc, bytes(raw)), ".glb")


@pytest.mark.parametrize("form", ["gltf", "embedded"])
def test_fixtures_in_every_form_survive_field_deletion(tmp_path, form):
    # Exhaustive, not random: delete each field of the strip once, in .gltf and embedded form.
    doc, blob = SOURCES["two_bone_strip"]
    paths = [p for p in json_paths(doc) if p and isinstance(p[-1], str)]
    for i, path in enumerate(paths):
        edited = json.loads(json.dumps(doc))
        parent = edited
        for key in path[:-1]:
            parent = parent[key]
        del parent[path[-1]]
        if path[0] == "buffers":
            continue  # save_dict needs buffers[0] to place the data
        with contextlib.suppress(SkinrenderError):
            load_asset(builders.save_dict(edited, blob, tmp_path, f"d{i}", form), limits=LIMITS)
    assert len(paths) > 100


MODELS = Path(__file__).resolve().parents[3] / "shared" / "models"
REAL = {
    name: (MODELS / name).read_bytes()
    for name in ("Fox.glb", "RiggedSimple.glb", "CesiumMan.glb")
    if (MODELS / name).is_file()
}


@pytest.mark.models
@pytest.mark.skipif(not REAL, reason=f"real-world models not present at {MODELS}")
@FUZZ
@given(data=st.data())
def test_mutated_real_files(data):
    # Real exporters' files, corrupted: bytes anywhere (header, JSON, images, BIN), then maybe cut short.
    load_or_our_error(corrupted(data, REAL[data.draw(st.sampled_from(sorted(REAL)), label="model")]), ".glb")


# -- issue 16: graph depth, file-level budgets and absurd numbers ------------------------------


def _reference_hierarchy(children: list[list[int]], listed: list[int] | None) -> tuple[list[int], list[bool]]:
    """Depth and scene membership by walking up from each node (quadratic, fine for the small graphs here)."""
    parent = [-1] * len(children)
    for i, kids in enumerate(children):
        for child in kids:
            parent[child] = i
    depth, member = [], []
    roots = set(listed) if listed is not None else {i for i, p in enumerate(parent) if p == -1}
    for i in range(len(children)):
        d, node, shown = 0, i, i in roots
        while parent[node] != -1:
            node = parent[node]
            d += 1
            shown = shown or node in roots
        depth.append(d)
        member.append(shown)
    return depth, member


@FUZZ
@given(data=st.data())
def test_random_node_graphs_load_with_the_reference_depths_or_fail_with_our_error(data):
    n = data.draw(st.integers(1, 60), label="nodes")
    children = [data.draw(st.lists(st.integers(0, n - 1), max_size=3), label=f"children[{i}]") for i in range(n)]
    if data.draw(st.booleans(), label="deep"):  # a long chain hung under node 0: depth, not breadth
        extra = data.draw(st.integers(100, 3000), label="chain")
        children[0] = children[0] + [n]
        children += [[n + k + 1] for k in range(extra - 1)] + [[]]
    doc = {"asset": {"version": "2.0"}, "nodes": [{"children": kids} if kids else {} for kids in children]}
    listed = None
    if data.draw(st.booleans(), label="scene"):
        listed = data.draw(st.lists(st.integers(0, len(children) - 1), max_size=4, unique=True), label="listed")
        doc["scenes"], doc["scene"] = [{"nodes": listed}], 0
    try:
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "g.gltf"
            path.write_text(json.dumps(doc))
            asset = load_asset(path, limits=LIMITS)
    except SkinrenderError:
        return
    depth, member = _reference_hierarchy(children, listed)
    order = asset.nodes.gltf_index
    assert asset.nodes.depth.tolist() == [depth[g] for g in order]
    assert asset.nodes.in_scene.tolist() == [member[g] for g in order]


@FUZZ
@given(source=st.sampled_from(sorted(SOURCES)), data=st.data())
def test_repetition_is_refused_by_the_budgets_before_anything_is_allocated(source, data):
    doc, blob = SOURCES[source]
    doc = json.loads(json.dumps(doc))
    first = len(doc["accessors"])
    copies = data.draw(st.integers(1, 2000), label="copies")
    count = data.draw(st.sampled_from([1, 1000, 10**6, 10**7]), label="count")
    doc["accessors"] += [{"componentType": 5126, "count": count, "type": "VEC3"}] * copies  # zero-filled
    prims = [{"attributes": {"POSITION": first + i}} for i in range(copies)]
    if data.draw(st.booleans(), label="targets"):
        prims = [{"attributes": {"POSITION": first}, "targets": [{"POSITION": first}] * copies}]
    doc["meshes"] = doc.get("meshes", []) + [{"primitives": prims}]
    budgets = Limits(
        max_accessor_bytes=16 * 1024**2,
        max_vertices=10**7,
        max_vertex_bytes=64 * 1024**2,
        max_morph_bytes=64 * 1024**2,
        max_animation_keys=10_000,
    )
    fd, path = tempfile.mkstemp(suffix=".glb")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(builders.glb_bytes(doc, blob))
        load_asset(path, limits=budgets)
    except SkinrenderError:
        pass
    finally:
        os.unlink(path)


ODD_NUMBERS = [5e-324, 1e-300, 1e-9, 1e9, 1e12, 3e38, 1e308]
NUMBERS = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(ODD_NUMBERS)


@FUZZ
@given(
    fps=NUMBERS,
    start=NUMBERS,
    length=NUMBERS,
    which=st.sampled_from(["frames", "duration", "loops", None]),
    amount=NUMBERS,
)
def test_absurd_frame_timing_is_our_error_or_a_bounded_finite_plan(fps, start, length, which, amount):
    from skinrender.job import TimeSpec
    from skinrender.timing import plan_frames

    given_count = (
        {}
        if which is None
        else {which: int(min(abs(amount), 1e15)) if which == "frames" and math.isfinite(amount) else amount}
    )
    if which == "frames" and not math.isfinite(amount):
        given_count = {"frames": 10**18}
    try:
        plan = plan_frames(TimeSpec(fps=fps, start=start, **given_count), length, max_frames=100_000)
    except SkinrenderError:
        return
    assert 1 <= plan.total <= 100_000 and len(plan.indices) <= plan.total
    assert np.isfinite(plan.times).all()


@FUZZ
@given(values=st.lists(NUMBERS, min_size=12, max_size=12), turntable=st.booleans(), explicit=st.booleans())
def test_absurd_cameras_are_our_error_or_finite_matrices(values, turntable, explicit):
    from skinrender.camera import place_camera, turntable_turns
    from skinrender.drawlist import box_corners
    from skinrender.job import RenderJob

    hull = box_corners(np.array([-1.0, 0.0, -1.0]), np.array([1.0, 2.0, 1.0])).reshape(-1, 3)
    try:
        spec = RenderJob.from_options(
            {
                "camera": values[0:3] if explicit else None,
                "target": values[3:6],
                "up": values[6:9],
                "fov": values[9],
                "azimuth": values[10],
                "elevation": values[11],
                "turntable": turntable,
                "turns": values[10],
            }
        ).camera  # the camera as every front end checks it
        camera = place_camera(spec, hull, 1.5, 4)
        views, projection = camera.views(turntable_turns(spec, np.arange(4), 4, 1.0)), camera.projection
    except SkinrenderError:
        return
    assert np.isfinite(views).all() and np.isfinite(projection).all()
