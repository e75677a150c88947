"""KHR_draco_mesh_compression and EXT_meshopt_compression: decoded values against the uncompressed originals.

The fixtures in tests/fixtures/compressed/ were written by gltf-transform (make_compressed.py there).
meshopt is lossless on the vertices once quantized, so a meshopt file must decode to exactly the arrays
of the same model reordered and quantized by gltf-transform without compression; its filters are lossy
and are checked against the step their bit count allows. Draco quantizes positions to 14 bits and generic
attributes (weights) to 12 over the attribute's range, so values may move by half a step.
"""

from __future__ import annotations

import json
import re
import tracemalloc
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from fixtures import builders
from skinrender.anim.skin import morph
from skinrender.errors import GltfValidationError, ResourceLimitError
from skinrender.gltf import Limits, load_asset
from skinrender.gltf.document import read_document

COMPRESSED = Path(__file__).resolve().parents[1] / "fixtures" / "compressed"
DANCER = resources.files("skinrender") / "data" / "dancer.glb"


def load(name: str):
    return load_asset(COMPRESSED / f"{name}.glb")


def primitives(asset):
    return [p for mesh in asset.meshes for p in mesh.primitives]


def canonical_triangles(indices: np.ndarray) -> np.ndarray:
    """(T, 3) triangles each rotated to start at its smallest index (rotation keeps the winding)."""
    t = indices.reshape(-1, 3)
    first = t.argmin(1)
    return np.stack([t[np.arange(len(t)), (first + k) % 3] for k in range(3)], 1)


def doc_and_blob(name: str) -> tuple[dict, bytes]:
    doc = read_document(COMPRESSED / f"{name}.glb", Limits())
    return json.loads(json.dumps(doc.json)), doc.bin


def save_edited(tmp_path, name: str, edit) -> Path:
    doc, blob = doc_and_blob(name)
    data = bytearray(blob)
    grown = edit(doc, data)  # edits in place, or returns a longer blob
    return builders.save_dict(doc, bytes(data if grown is None else grown), tmp_path, f"{name}_edited", "glb")


# --- meshopt ------------------------------------------------------------------------------------

MESHOPT = ["dancer", "strip", "morph", "tristrip"]


def test_meshopt_fixtures_cover_every_codec_and_filter():
    seen = set()
    for name in MESHOPT:
        doc, _ = doc_and_blob(f"{name}_meshopt")
        assert "EXT_meshopt_compression" in doc["extensionsRequired"]
        for view in doc["bufferViews"]:
            ext = view.get("extensions", {}).get("EXT_meshopt_compression")
            if ext:
                seen |= {ext["mode"], ext.get("filter", "NONE")}
    assert seen == {"ATTRIBUTES", "TRIANGLES", "INDICES", "NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL"}


@pytest.mark.parametrize("name", MESHOPT)
def test_meshopt_decodes_vertices_exactly(name):
    packed, plain = load(f"{name}_meshopt"), load(f"{name}_quantized")
    assert len(primitives(packed)) == len(primitives(plain)) > 0
    for p, q in zip(primitives(packed), primitives(plain)):
        np.testing.assert_array_equal(p.positions, q.positions)
        for field in ("joints", "weights", "morph_positions"):
            a, b = getattr(p, field), getattr(q, field)
            assert (a is None) == (b is None), field
            if a is not None:
                np.testing.assert_array_equal(a, b, err_msg=field)
        # The TRIANGLES codec may rotate a triangle's corners, never change its winding or order.
        np.testing.assert_array_equal(canonical_triangles(p.indices), canonical_triangles(q.indices))
        # OCTAHEDRAL: the 8-bit normals of the quantized file re-encoded on an 8-bit octahedral grid,
        # whose step is 2/127 per component; renormalising may add as much again.
        np.testing.assert_allclose(p.normals, q.normals, atol=2 * 2 / 127)
    for s, t in zip(packed.skins, plain.skins):
        np.testing.assert_array_equal(s.inverse_bind, t.inverse_bind)


@pytest.mark.parametrize("name", ["dancer", "strip"])
def test_meshopt_animation_filters_stay_within_their_step(name):
    # gltf-transform stores rotations with QUATERNION at 16 bits: three components in
    # [-1/sqrt 2, 1/sqrt 2] on a 15-bit signed grid (step 1/(sqrt 2 * 32767)); the fourth is rebuilt
    # and the result normalised, which can double the error. Translations use EXPONENTIAL with a
    # 12-bit signed mantissa and one exponent per vector: error <= |largest component| * 2**-11.
    packed, plain = load(f"{name}_meshopt"), load(f"{name}_quantized")
    kinds = set()
    for c, d in zip(packed.clips, plain.clips):
        for a, b in zip(c.channels, d.channels):
            assert (a.node, a.path) == (b.node, b.path)
            np.testing.assert_array_equal(a.times, b.times)
            if a.path == "rotation":  # q and -q are one rotation: the filter may store either
                sign = np.sign((a.values * b.values).sum(-1, keepdims=True))
                np.testing.assert_allclose(a.values * sign, b.values, atol=2 / (np.sqrt(2) * 32767))
            elif a.path in ("translation", "scale"):
                bound = np.abs(b.values).max(-1, keepdims=True) * 2.0**-11
                assert (np.abs(a.values - b.values) <= bound + 1e-9).all(), a.path
            kinds.add(a.path)
    assert {"rotation", "translation"} <= kinds


def test_meshopt_views_decode_before_sparse_and_images_are_read(tmp_path):
    # Values decoded from a compressed view are ordinary bytes to the accessor reader: a sparse
    # accessor over the decoded POSITION replaces vertex 0 like on any view.
    def edit(doc, blob):
        prim = doc["meshes"][0]["primitives"][0]
        blob += np.uint16([0, 0]).tobytes() + np.int16([7, 7, 7, 0]).tobytes()
        doc["bufferViews"] += [
            {"buffer": 0, "byteOffset": len(blob) - 12, "byteLength": 4},
            {"buffer": 0, "byteOffset": len(blob) - 8, "byteLength": 8},
        ]
        n = len(doc["bufferViews"])
        doc["buffers"][0]["byteLength"] = len(blob)
        doc["accessors"][prim["attributes"]["POSITION"]]["sparse"] = {
            "count": 1,
            "indices": {"bufferView": n - 2, "componentType": 5123},
            "values": {"bufferView": n - 1},
        }
        return blob

    plain = primitives(load("strip_meshopt"))[0]
    doc, _ = doc_and_blob("strip_meshopt")
    acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]
    assert acc["componentType"] == 5122 and acc["type"] == "VEC3"  # int16 VEC3: 6 bytes, padded to 8
    edited = primitives(load_asset(save_edited(tmp_path, "strip_meshopt", edit)))[0]
    expected = plain.positions.copy()
    expected[0] = 7 / 32767 if acc.get("normalized") else 7
    np.testing.assert_array_equal(edited.positions, expected)


def _first_ext_view(doc: dict, mode: str | None = None) -> tuple[int, dict]:
    for i, view in enumerate(doc["bufferViews"]):
        ext = view.get("extensions", {}).get("EXT_meshopt_compression")
        if ext and (mode is None or ext["mode"] == mode):
            return i, ext
    raise AssertionError(f"no {mode} view")


@pytest.mark.parametrize("mode", ["ATTRIBUTES", "TRIANGLES", "INDICES"])
def test_corrupt_meshopt_data_is_a_validation_error_naming_the_view(tmp_path, mode):
    name = "tristrip_meshopt" if mode == "INDICES" else "strip_meshopt"

    def edit(doc, blob):
        _, ext = _first_ext_view(doc, mode)
        start = ext.get("byteOffset", 0)
        blob[start : start + ext["byteLength"]] = b"\xff" * ext["byteLength"]

    i, _ = _first_ext_view(doc_and_blob(name)[0], mode)
    with pytest.raises(
        GltfValidationError,
        match=rf"bufferViews\[{i}\]\.extensions\.EXT_meshopt_compression: "
        rf"the {mode} data cannot be decoded",
    ):
        load_asset(save_edited(tmp_path, name, edit))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            lambda ext, view: ext.update(count=ext["count"] + 1),
            r"count \d+ x byteStride \d+ is more than the view's byteLength",
        ),
        (
            lambda ext, view: ext.update(filter="QUATERNION", byteStride=4, count=view["byteLength"] // 4),
            r"byteStride: 4 is not allowed with filter QUATERNION \(must be 8\)",
        ),
        (lambda ext, view: ext.update(mode="SHUFFLE"), r"mode: 'SHUFFLE' is not one of ATTRIBUTES, TRIANGLES, INDICES"),
        (lambda ext, view: ext.update(byteLength=10**9), r"ends at byte 1,000,000,\d+ but buffers\[0\] has"),
        (lambda ext, view: ext.update(buffer=1), r"buffer: buffers\[1\] is a fallback buffer"),
    ],
)
def test_bad_meshopt_json_is_a_validation_error_with_the_path(tmp_path, change, message):
    def edit(doc, blob):
        i, ext = _first_ext_view(doc, "ATTRIBUTES")
        change(ext, doc["bufferViews"][i])

    i, _ = _first_ext_view(doc_and_blob("strip_meshopt")[0], "ATTRIBUTES")
    with pytest.raises(
        GltfValidationError, match=rf"bufferViews\[{i}\]\.extensions\.EXT_meshopt_compression\.?\w*:? ?.*{message}"
    ):
        load_asset(save_edited(tmp_path, "strip_meshopt", edit))


def test_a_view_longer_than_its_decoded_data_is_zero_padded(tmp_path):
    def edit(doc, blob):
        i, _ = _first_ext_view(doc, "TRIANGLES")
        doc["bufferViews"][i]["byteLength"] += 8
        doc["buffers"][1]["byteLength"] += 8

    plain, padded = load("strip_meshopt"), load_asset(save_edited(tmp_path, "strip_meshopt", edit))
    np.testing.assert_array_equal(primitives(padded)[0].indices, primitives(plain)[0].indices)


def test_a_plain_view_into_the_fallback_buffer_is_invalid(tmp_path):
    def edit(doc, blob):
        i, _ = _first_ext_view(doc)
        del doc["bufferViews"][i]["extensions"]

    i, _ = _first_ext_view(doc_and_blob("strip_meshopt")[0])
    with pytest.raises(
        GltfValidationError, match=rf"bufferViews\[{i}\]: is not compressed but points into fallback buffers\[1\]"
    ):
        load_asset(save_edited(tmp_path, "strip_meshopt", edit))


def test_a_huge_meshopt_count_is_refused_before_decoding(tmp_path):
    def edit(doc, blob):
        i, ext = _first_ext_view(doc, "ATTRIBUTES")
        ext["count"] = 2**28
        doc["bufferViews"][i]["byteLength"] = ext["count"] * ext["byteStride"]
        doc["buffers"][1]["byteLength"] = 2**40

    with pytest.raises(Exception, match="max_accessor_bytes") as info:
        load_asset(save_edited(tmp_path, "strip_meshopt", edit), limits=Limits(max_accessor_bytes=2**20))
    assert info.value.exit_code == 2


def test_views_declaring_gigabytes_are_refused_before_any_is_decoded(tmp_path):
    # 12 extra views of 10**9 bytes each (each under max_accessor_bytes), all decoding the same
    # 47 compressed bytes and zero-padded to their byteLength: 12 GB asked for by a 7 kB file.
    def edit(doc, blob):
        first = doc["bufferViews"][0]
        extra = 10**9
        doc["bufferViews"] += [{**first, "byteOffset": 320 + k * extra, "byteLength": extra} for k in range(12)]
        doc["buffers"][1]["byteLength"] = 320 + 12 * extra

    path = save_edited(tmp_path, "strip_meshopt", edit)
    assert path.stat().st_size < 8000  # a few kB
    budget = Limits().max_decoded_bytes
    crossing = 9 + next(k for k in range(12) if (k + 1) * 10**9 + 320 > budget)  # the view that crosses it
    tracemalloc.start()
    try:
        with pytest.raises(
            ResourceLimitError,
            match=rf"bufferViews\[{crossing}\]\.extensions\.EXT_meshopt_compression: .* "
            rf"more than the limit max_decoded_bytes={budget:,}",
        ):
            load_asset(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 32 * 1024**2


def test_the_decoded_budget_counts_every_compressed_view_of_the_file():
    views = doc_and_blob("strip_meshopt")[0]["bufferViews"]
    total = sum(v["byteLength"] for v in views if "EXT_meshopt_compression" in v.get("extensions", {}))
    assert total == 320  # the fallback buffer's size: every view decodes into it
    load_asset(COMPRESSED / "strip_meshopt.glb", limits=Limits(max_decoded_bytes=total))
    last = max(i for i, v in enumerate(views) if "extensions" in v)
    with pytest.raises(ResourceLimitError, match=rf"bufferViews\[{last}\]\..* to {total:,}, more than the limit"):
        load_asset(COMPRESSED / "strip_meshopt.glb", limits=Limits(max_decoded_bytes=total - 1))


# --- Draco --------------------------------------------------------------------------------------


def _draco_pairs(name: str, tmp_path):
    original = (
        load_asset(DANCER) if name == "dancer" else load_asset(builders.save(builders.two_bone_strip(), tmp_path, "s"))
    )
    return zip(primitives(original), primitives(load(f"{name}_draco")), strict=True)


@pytest.mark.parametrize("name", ["dancer", "strip"])
def test_draco_decodes_within_the_quantisation_step(name, tmp_path):
    for p, q in _draco_pairs(name, tmp_path):
        assert q.vertex_count == p.vertex_count and len(q.indices) == len(p.indices)
        # Draco's grid: range = largest extent over the axes, 2**bits - 1 steps; a value moves <= step / 2.
        step = (p.positions.max(0) - p.positions.min(0)).max() / (2**14 - 1)
        gap = np.abs(q.positions[:, None] - p.positions[None]).max(2)  # (V decoded, V original), Chebyshev
        match = gap.argmin(1)
        assert (gap[np.arange(len(match)), match] <= step / 2 + 1e-6).all()
        assert len(np.unique(match)) == p.vertex_count  # Draco reorders the vertices; each is matched once
        np.testing.assert_array_equal(q.joints, p.joints[match])  # integers: lossless
        np.testing.assert_allclose(q.weights, p.weights[match], atol=1 / (2**12 - 1))  # 12-bit generic, renormalised
        np.testing.assert_allclose(q.normals, p.normals[match], atol=4 / (2**10 - 1))  # 10-bit octahedral
        renumbered = canonical_triangles(match[q.indices].astype(np.uint32))
        original = canonical_triangles(p.indices)
        np.testing.assert_array_equal(np.unique(renumbered, axis=0), np.unique(original, axis=0))


def test_draco_keeps_eight_influences():
    # JOINTS_0/1 and WEIGHTS_0/1 are four Draco "generic" attributes: only the ids tell them apart.
    prim = primitives(load("eight_draco"))[0]
    np.testing.assert_array_equal(prim.joints, np.tile(np.arange(8), (3, 1)))
    np.testing.assert_allclose(prim.weights, np.tile(builders.EIGHT_WEIGHTS, (3, 1)), atol=1 / (2**12 - 1))


def _draco_ext(doc: dict) -> dict:
    return doc["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]


def test_draco_attributes_are_found_by_the_ids_the_extension_gives(tmp_path):
    # Swapping the ids of POSITION and NORMAL in the JSON swaps what is read: attributes are looked
    # up by unique id, not by the order or the type of Draco's attributes.
    def edit(doc, blob):
        ids = _draco_ext(doc)["attributes"]
        ids["POSITION"], ids["NORMAL"] = ids["NORMAL"], ids["POSITION"]

    normal = primitives(load("strip_draco"))[0]
    swapped = primitives(load_asset(save_edited(tmp_path, "strip_draco", edit)))[0]
    np.testing.assert_array_equal(swapped.positions, normal.normals)
    np.testing.assert_array_equal(swapped.normals, normal.positions)


def test_draco_values_take_the_accessor_type(tmp_path):
    # JOINTS_0 declared as unsigned bytes: the decoded joints (0 and 1) fit and come back as the
    # same joint indices; the accessor, not Draco, says what type the values have.
    def edit(doc, blob):
        acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["JOINTS_0"]]
        acc["componentType"] = 5121

    a = primitives(load("strip_draco"))[0]
    b = primitives(load_asset(save_edited(tmp_path, "strip_draco", edit)))[0]
    np.testing.assert_array_equal(a.joints, b.joints)


def test_draco_values_outside_the_accessor_type_are_a_validation_error(tmp_path):
    # Primitive 0 of the dancer has 1,292 vertices: its decoded indices do not fit unsigned bytes.
    def edit(doc, blob):
        doc["accessors"][doc["meshes"][0]["primitives"][0]["indices"]]["componentType"] = 5121

    with pytest.raises(
        GltfValidationError,
        match=r"meshes\[0\]\.primitives\[0\]\.indices: decodes to values 0\.\.1291, outside the uint8 range of accessors",
    ):
        load_asset(save_edited(tmp_path, "dancer_draco", edit))


@pytest.mark.parametrize(
    ("edit", "where", "message"),
    [
        (
            lambda doc, blob: _draco_ext(doc)["attributes"].update(WEIGHTS_0=9),
            "extensions.KHR_draco_mesh_compression.attributes.WEIGHTS_0",
            r"Draco attribute id 9 is not in the data",
        ),
        (
            lambda doc, blob: doc["accessors"][doc["meshes"][0]["primitives"][0]["indices"]].update(count=9),
            "indices",
            r"decodes to 12 x 1 values but accessors\[\d+\] is 9 x SCALAR",
        ),
        (
            lambda doc, blob: doc["accessors"][doc["meshes"][0]["primitives"][0]["indices"]].update(type="VEC2"),
            "indices",
            r"accessors\[\d+\] must be SCALAR",
        ),
        (
            lambda doc, blob: _draco_ext(doc)["attributes"].update(TEXCOORD_0=0),
            "extensions.KHR_draco_mesh_compression.attributes.TEXCOORD_0",
            "names an attribute the primitive does not have",
        ),
        (
            lambda doc, blob: doc["meshes"][0]["primitives"][0].update(mode=5),
            "mode",
            r"a Draco-compressed primitive must be TRIANGLES \(mode 4\)",
        ),
    ],
)
def test_bad_draco_primitives_are_validation_errors_with_the_path(tmp_path, edit, where, message):
    with pytest.raises(GltfValidationError, match=rf"meshes\[0\]\.primitives\[0\]\.{where}: {message}") as info:
        load_asset(save_edited(tmp_path, "strip_draco", edit))
    assert info.value.exit_code == 2


@pytest.mark.parametrize("fill", [b"\x00", b"\xff", b"\x07"])
def test_corrupt_draco_data_is_a_validation_error(tmp_path, fill):
    def edit(doc, blob):
        view = doc["bufferViews"][_draco_ext(doc)["bufferView"]]
        start = (
            view.get("byteOffset", 0) + 11
        )  # keep the 11-byte header ("DRACO", version, mesh, method), break the rest
        blob[start : start + view["byteLength"] - 11] = fill * (view["byteLength"] - 11)

    with pytest.raises(
        GltfValidationError,
        match=r"meshes\[0\]\.primitives\[0\]\.extensions\.KHR_draco_mesh_compression: "
        r"(the Draco data in bufferViews\[\d+\] cannot be decoded|decodes to)",
    ):
        load_asset(save_edited(tmp_path, "strip_draco", edit))


def _draco_method(name: str) -> int:
    """The encoding method byte of the first Draco stream (after "DRACO", version, encoder type): 0 sequential, 1 edgebreaker."""
    doc, blob = doc_and_blob(name)
    view = doc["bufferViews"][_draco_ext(doc)["bufferView"]]
    return blob[view.get("byteOffset", 0) + 8]


def test_draco_morph_targets_apply_to_the_decoded_vertices_in_order(tmp_path):
    # Morph targets stay plain accessors written in the decoded vertex order; gltf-transform keeps
    # that order by encoding such primitives with Draco's sequential method (edgebreaker elsewhere).
    assert (_draco_method("morph_draco"), _draco_method("strip_draco")) == (0, 1)
    p = primitives(load_asset(builders.save(builders.morph_target(), tmp_path, "m")))[0]
    q = primitives(load("morph_draco"))[0]
    assert q.target_count == p.target_count == 1 and q.vertex_count == p.vertex_count
    np.testing.assert_array_equal(q.indices, p.indices)  # sequential: no reordering of vertices or faces
    step = (p.positions.max(0) - p.positions.min(0)).max() / (2**14 - 1)
    weights = np.array([[0.0], [0.5], [1.0]])
    (decoded, decoded_normals), (original, original_normals) = morph(q, weights), morph(p, weights)
    np.testing.assert_allclose(decoded, original, atol=step / 2 + 1e-6)  # vertex i against vertex i
    np.testing.assert_allclose(decoded_normals, original_normals, atol=4 / (2**10 - 1))
    np.testing.assert_array_equal(original[2, 2], [1, 1, 1])  # the lift the builder documents reaches z = 1


def test_a_draco_morph_target_of_the_wrong_count_exits_2_with_its_path(tmp_path, capsys):
    from skinrender.cli import main

    def edit(doc, blob):
        target = doc["meshes"][0]["primitives"][0]["targets"][0]
        doc["accessors"][target["POSITION"]]["count"] = 3

    assert main(["info", str(save_edited(tmp_path, "morph_draco", edit))]) == 2
    err = capsys.readouterr().err
    assert re.search(
        r"meshes\[0\]\.primitives\[0\]\.targets\[0\]\.POSITION: accessors\[\d+\] must be VEC3 with 4 elements", err
    )
    assert "Traceback" not in err


def test_corrupt_compressed_files_exit_2_naming_the_json_path(tmp_path, capsys):
    from skinrender.cli import main

    def break_draco(doc, blob):
        view = doc["bufferViews"][_draco_ext(doc)["bufferView"]]
        blob[view.get("byteOffset", 0) + 11 : view.get("byteOffset", 0) + view["byteLength"]] = b"\xff" * (
            view["byteLength"] - 11
        )

    def break_meshopt(doc, blob):
        _, ext = _first_ext_view(doc, "TRIANGLES")
        blob[ext.get("byteOffset", 0) : ext.get("byteOffset", 0) + ext["byteLength"]] = b"\xff" * ext["byteLength"]

    for name, edit, where in (
        ("strip_draco", break_draco, "meshes[0].primitives[0].extensions.KHR_draco_mesh_compression"),
        ("strip_meshopt", break_meshopt, ".extensions.EXT_meshopt_compression"),
    ):
        assert main(["info", str(save_edited(tmp_path, name, edit))]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and where in err and "Traceback" not in err


def test_draco_accessors_count_towards_the_decoded_budget():
    doc, _ = doc_and_blob("strip_draco")
    prim = doc["meshes"][0]["primitives"][0]
    filled = [prim["indices"], *prim["attributes"].values()]
    accessors = doc["accessors"]
    sizes = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}
    total = sum(accessors[i]["count"] * sizes[accessors[i]["type"]] * 4 for i in filled)
    load_asset(COMPRESSED / "strip_draco.glb", limits=Limits(max_decoded_bytes=total))
    with pytest.raises(
        ResourceLimitError,
        match=rf"accessors\[{filled[-1]}\]: brings .* to {total:,}, more than the limit max_decoded_bytes",
    ):
        load_asset(COMPRESSED / "strip_draco.glb", limits=Limits(max_decoded_bytes=total - 1))
