"""File-level budgets: a few kB of JSON must not ask for gigabytes by repetition (issue 16)."""

from __future__ import annotations

import json
import re
import struct
import zlib

import imageio.v3 as iio
import numpy as np
import pytest

from fixtures import builders
from skinrender import options
from skinrender.errors import GltfLoadError, OptionError, ResourceLimitError
from skinrender.gltf import Limits, load_asset
from skinrender.limits import POSE_BYTES_PER_NODE_FRAME, chunk_frames


def _strip_doc():
    gltf = builders.two_bone_strip()
    return builders.as_dict(gltf), gltf.binary_blob()


def _save(tmp_path, doc, blob, name="b"):
    return builders.save_dict(doc, blob, tmp_path, name, "glb")


def test_zero_filled_accessors_without_buffer_views_are_bounded_in_sum(tmp_path):
    doc, blob = _strip_doc()
    # 1,000 primitives, each with its own zero-filled (no bufferView) POSITION of 1M vertices:
    # 12 MB each passes every per-item limit, 12 GB in all must not.
    first = len(doc["accessors"])
    doc["accessors"] += [{"componentType": 5126, "count": 1_000_000, "type": "VEC3"} for _ in range(1000)]
    doc["meshes"].append({"primitives": [{"attributes": {"POSITION": first + i}} for i in range(1000)]})
    path = _save(tmp_path, doc, blob)
    expected = (
        r"meshes: 12,000,000,\d+ bytes of decoded vertex data is more than the limit "
        r"max_vertex_bytes=4,294,967,296; .* --limit max_vertex_bytes=N"
    )
    with pytest.raises(ResourceLimitError, match=expected):
        load_asset(path)


def test_an_accessor_shared_by_many_primitives_counts_once(tmp_path):
    doc, blob = _strip_doc()
    position = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
    doc["meshes"].append({"primitives": [{"attributes": {"POSITION": position}} for _ in range(500)]})
    # 6 vertices x 12 bytes, counted once, plus the strip's other attributes: far below 1,000 bytes
    asset = load_asset(_save(tmp_path, doc, blob), limits=Limits(max_vertex_bytes=1000))
    assert len(asset.meshes[1].primitives) == 500


def test_morph_targets_times_vertices_are_bounded(tmp_path):
    gltf = builders.morph_target()
    doc, blob = builders.as_dict(gltf), gltf.binary_blob()
    prim = doc["meshes"][0]["primitives"][0]
    prim["targets"] = prim["targets"] * 10_000  # every target shares one accessor
    doc["meshes"][0]["weights"] = [0.0] * 10_000
    del doc["animations"]  # its weight keys are for one target
    # expanded: 10,000 targets x 4 vertices x 3 x 4 bytes x (POSITION + NORMAL) = 960,000 bytes
    expected = r"targets: 960,000 bytes of morph target deltas .* max_morph_bytes=500,000"
    with pytest.raises(ResourceLimitError, match=expected):
        load_asset(builders.save_dict(doc, blob, tmp_path, "m", "glb"), limits=Limits(max_morph_bytes=500_000))


def test_total_animation_keys_are_bounded_and_a_shared_input_counts_once(tmp_path):
    doc, blob = _strip_doc()
    anim = doc["animations"][0]
    times = anim["samplers"][0]["input"]
    assert anim["samplers"][1]["input"] == times  # the strip's two samplers share 2 key times
    load_asset(_save(tmp_path, doc, blob, "ok"), limits=Limits(max_animation_keys=2))
    other = dict(doc["accessors"][times])
    doc["accessors"].append(other)
    anim["samplers"][1]["input"] = len(doc["accessors"]) - 1
    with pytest.raises(
        ResourceLimitError,
        match=r"animations: 4 animation keys in all is more than the limit "
        r"max_animation_keys=2",
    ):
        load_asset(_save(tmp_path, doc, blob, "two"), limits=Limits(max_animation_keys=2))


def test_channels_sharing_a_sampler_share_its_keys(tmp_path):
    doc, blob = _strip_doc()
    anim = doc["animations"][0]
    anim["channels"].append({"sampler": 0, "target": {"node": 2, "path": "translation"}})
    asset = load_asset(_save(tmp_path, doc, blob))
    a, b = (ch for ch in asset.clips[0].channels if ch.path == "translation")
    assert a.node != b.node and a.values is b.values and a.times is b.times


def _with_images(tmp_path, data: bytes, count: int, name="img"):
    doc, blob = _strip_doc()
    doc["bufferViews"].append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
    doc["buffers"][0]["byteLength"] = len(blob) + len(data)
    doc["images"] = [{"bufferView": len(doc["bufferViews"]) - 1, "mimeType": "image/png"} for _ in range(count)]
    return builders.save_dict(doc, blob + data, tmp_path, name, "glb")


def test_an_image_listed_many_times_is_decoded_once_and_counted_once(tmp_path):
    png = iio.imwrite("<bytes>", np.full((64, 64, 3), 9, np.uint8), extension=".png")
    asset = load_asset(_with_images(tmp_path, png, 50), limits=Limits(max_texture_pixels_total=4096))
    assert len(asset.images) == 50
    assert all(image.pixels is asset.images[0].pixels for image in asset.images)


def test_total_texture_pixels_are_bounded(tmp_path):
    doc, blob = _strip_doc()
    blobs = [iio.imwrite("<bytes>", np.full((64, 64, 3), v, np.uint8), extension=".png") for v in (1, 2)]
    doc["images"] = []
    for data in blobs:
        doc["bufferViews"].append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
        doc["images"].append({"bufferView": len(doc["bufferViews"]) - 1})
        blob += data + b"\0" * (-len(data) % 4)
    doc["buffers"][0]["byteLength"] = len(blob)
    with pytest.raises(
        ResourceLimitError,
        match=r"images\[1\]: 8,192 decoded texture pixels in all is more than the "
        r"limit max_texture_pixels_total=8,000",
    ):
        load_asset(builders.save_dict(doc, blob, tmp_path, "t", "glb"), limits=Limits(max_texture_pixels_total=8000))


def _png_header_only(width: int, height: int) -> bytes:
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IEND", b"")


def test_a_900_megapixel_texture_is_reported_with_its_real_size(tmp_path):
    # Pillow refuses to report the size of a "decompression bomb"; the message must still be true.
    path = _with_images(tmp_path, _png_header_only(30_000, 30_000), 1)
    with pytest.raises(
        ResourceLimitError,
        match=r"images\[0\]: 900,000,000 pixels is more than the limit "
        r"max_texture_pixels=268,435,456",
    ):
        load_asset(path)


def test_memory_error_while_decoding_an_image_is_not_reported_as_a_bad_image(tmp_path, monkeypatch):
    from PIL import Image as PILImage

    def exhausted(*args, **kwargs):
        raise MemoryError

    png = iio.imwrite("<bytes>", np.zeros((4, 4, 3), np.uint8), extension=".png")
    monkeypatch.setattr(PILImage.Image, "convert", exhausted)  # the decode to RGBA runs out of memory
    with pytest.raises(MemoryError):
        load_asset(_with_images(tmp_path, png, 1))
    monkeypatch.undo()
    with pytest.raises(GltfLoadError, match="cannot decode the image"):  # a bad image is still a bad image
        load_asset(_with_images(tmp_path, b"\x89PNG\r\n\x1a\nbroken", 1, "bad"))


def test_chunk_frames_keeps_a_chunks_pose_arrays_under_the_budget():
    budget = 256 * 1024**2
    assert chunk_frames(67, budget) == 64  # a real rig: memory does not bind
    frames = chunk_frames(100_000, budget)  # a 100,000-node file: 64 frames would be ~3.3 GB
    assert frames == budget // (100_000 * POSE_BYTES_PER_NODE_FRAME) == 5
    assert frames * 100_000 * POSE_BYTES_PER_NODE_FRAME <= budget
    assert chunk_frames(10_000_000, budget) == 1  # never zero


def test_limits_must_be_positive_whole_numbers():
    with pytest.raises(OptionError, match=r"--limit max_frames=0: must be a positive whole number"):
        Limits(max_frames=0)
    with pytest.raises(OptionError, match="max_nodes=1.5"):
        Limits(max_nodes=1.5)


def test_a_limit_states_its_real_range_at_both_ends():
    assert Limits(max_nodes=2**62).max_nodes == 2**62
    with pytest.raises(OptionError, match=r"--limit max_nodes=4611686018427387905: .* at most 2\*\*62"):
        Limits(max_nodes=2**62 + 1)
    assert options.limits(["max_nodes=4611686018427387904"]).max_nodes == 2**62
    for raw, reason in [(str(2**62 + 1), "at least 1 and at most 2**62"), ("0", "at least 1"), ("abc", "whole number")]:
        with pytest.raises(ValueError, match=re.escape(reason)):
            options.limits([f"max_nodes={raw}"])


def test_budget_json_is_tiny():
    # The point of the budgets: each of these files is a few kB.
    doc, _blob = _strip_doc()
    doc["accessors"] += [{"componentType": 5126, "count": 1_000_000, "type": "VEC3"} for _ in range(1000)]
    assert len(json.dumps(doc)) < 100_000
