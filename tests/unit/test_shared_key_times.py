"""Samplers that share an input accessor (as mocap exports write them): one times array for all of
them, each with its own values, exactly as each sampler decoded alone from the file's bytes.

The file is written by hand: nodes 0 -> (1, 2); accessor 0 holds key times shared by several
samplers of two animations, accessor 1 times of one sampler alone, the others their outputs.
"""

from __future__ import annotations

import numpy as np
import pytest

from fixtures import builders
from skinrender.errors import GltfValidationError
from skinrender.gltf import load_asset

SHARED_TIMES = np.float32([0.0, 0.5, 0.5, 1.0, 2.0])  # key 2 repeats key 1: dropped with a warning
OWN_TIMES = np.float32([0.0, 0.25, 3.0])
RNG = np.random.default_rng(24)
TRANSLATIONS = RNG.normal(size=(5, 3)).astype(np.float32)
ROTATIONS = RNG.normal(size=(5, 4)).astype(np.float32)  # not unit: normalised with a warning
SCALES = RNG.uniform(0.5, 2.0, size=(5, 3)).astype(np.float32)
OWN_TRANSLATIONS = RNG.normal(size=(3, 3)).astype(np.float32)


class File:
    """A glTF JSON dict and its one buffer, accessors appended one by one."""

    def __init__(self) -> None:
        self.blob = bytearray()
        self.doc: dict = {
            "asset": {"version": "2.0"},
            "scene": 0,
            "scenes": [{"nodes": [0]}],
            "nodes": [{"children": [1, 2]}, {}, {}],
            "buffers": [{"byteLength": 0}],
            "bufferViews": [],
            "accessors": [],
            "animations": [],
        }

    def view(self, data: bytes, pad: int = 0, **fields) -> int:
        self.blob += b"\0" * (-len(self.blob) % 4 + pad)
        self.doc["bufferViews"].append({"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(data), **fields})
        self.blob += data
        self.doc["buffers"][0]["byteLength"] = len(self.blob)
        return len(self.doc["bufferViews"]) - 1

    def accessor(self, values: np.ndarray, storage: str = "packed") -> int:
        """Store float32 ``values`` (K, C) as given, or strided, at an odd offset, sparse or as normalized int16."""
        count, width = values.shape
        acc = {"componentType": 5126, "count": count, "type": "SCALAR" if width == 1 else f"VEC{width}"}
        if storage == "packed":
            acc["bufferView"] = self.view(values.astype("<f4").tobytes())
        elif storage == "strided":  # each element followed by 4 bytes of another attribute
            padded = np.zeros((count, width + 1), "<f4")
            padded[:, :width] = values
            acc["bufferView"] = self.view(padded.tobytes(), byteStride=4 * (width + 1))
        elif storage == "odd offset":  # not on a 4-byte boundary (the spec forbids it; files do it)
            acc["bufferView"] = self.view(values.astype("<f4").tobytes(), pad=1)
        elif storage == "sparse":  # all but the last key in the bufferView; the last one substituted
            base = values.copy()
            base[-1] = 0
            acc["bufferView"] = self.view(base.astype("<f4").tobytes())
            indices = self.view(np.uint32([count - 1]).tobytes())
            substitute = self.view(values[-1:].astype("<f4").tobytes())
            acc["sparse"] = {
                "count": 1,
                "indices": {"bufferView": indices, "componentType": 5125},
                "values": {"bufferView": substitute},
            }
        elif storage == "normalized":
            acc["bufferView"] = self.view(np.round(values * 32767).astype("<i2").tobytes())
            acc["componentType"], acc["normalized"] = 5122, True
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def animation(self, samplers: list[tuple[int, int, str]], channels: list[tuple[int, int, str]]) -> None:
        """samplers: (input, output, interpolation); channels: (sampler, node, path)."""
        self.doc["animations"].append(
            {
                "samplers": [{"input": i, "output": o, "interpolation": interp} for i, o, interp in samplers],
                "channels": [{"sampler": s, "target": {"node": n, "path": p}} for s, n, p in channels],
            }
        )

    def save(self, tmp_path, name: str) -> str:
        return str(builders.save_dict(self.doc, bytes(self.blob), tmp_path, name, "glb"))


def stored(file: File, index: int) -> np.ndarray:
    """Accessor ``index`` decoded independently, from the file's bytes, as float64 (K, C)."""
    acc = file.doc["accessors"][index]
    view = file.doc["bufferViews"][acc["bufferView"]]
    width = 1 if acc["type"] == "SCALAR" else int(acc["type"][-1])
    dtype = "<i2" if acc.get("normalized") else "<f4"
    step = view.get("byteStride", np.dtype(dtype).itemsize * width) // np.dtype(dtype).itemsize
    flat = np.frombuffer(bytes(file.blob), dtype, acc["count"] * step, view["byteOffset"])
    out = flat.reshape(acc["count"], step)[:, :width]
    if acc.get("normalized"):
        out = np.maximum(out.astype(np.float32) / np.float32(32767), np.float32(-1))
    out = out.astype(np.float64)
    if "sparse" in acc:
        sparse = acc["sparse"]
        at = file.doc["bufferViews"][sparse["indices"]["bufferView"]]["byteOffset"]
        value_at = file.doc["bufferViews"][sparse["values"]["bufferView"]]["byteOffset"]
        where = np.frombuffer(bytes(file.blob), "<u4", sparse["count"], at)
        out[where] = np.frombuffer(bytes(file.blob), "<f4", sparse["count"] * width, value_at).reshape(-1, width)
    return out


@pytest.mark.parametrize("storage", ["packed", "strided", "odd offset", "sparse", "normalized"])
def test_samplers_sharing_an_input_share_its_times_and_keep_their_own_values(tmp_path, storage):
    file = File()
    shared, own = file.accessor(SHARED_TIMES[:, None]), file.accessor(OWN_TIMES[:, None])
    translation = file.accessor(TRANSLATIONS)
    rotation = file.accessor(ROTATIONS / np.abs(ROTATIONS).max() if storage == "normalized" else ROTATIONS, storage)
    scale, own_translation = file.accessor(SCALES), file.accessor(OWN_TRANSLATIONS)
    file.animation(
        [
            (shared, translation, "LINEAR"),
            (shared, rotation, "LINEAR"),
            (shared, scale, "STEP"),
            (own, own_translation, "LINEAR"),
        ],
        [(0, 1, "translation"), (1, 1, "rotation"), (1, 2, "rotation"), (2, 2, "scale"), (3, 0, "translation")],
    )
    file.animation([(shared, translation, "LINEAR")], [(0, 2, "translation")])
    asset = load_asset(file.save(tmp_path, "shared"))

    kept = [0, 1, 3, 4]  # the keys of the shared input that stay
    times = stored(file, shared)[kept, 0]
    rotations = stored(file, rotation)[kept]
    norms = np.sqrt((rotations**2).sum(axis=1))
    expected = [
        (1, "translation", times, stored(file, translation)[kept]),
        (1, "rotation", times, rotations / norms[:, None]),
        (2, "rotation", times, rotations / norms[:, None]),
        (2, "scale", times, stored(file, scale)[kept]),
        (0, "translation", stored(file, own)[:, 0], stored(file, own_translation)),
    ]
    first, second = asset.clips
    assert [(c.node, c.path) for c in first.channels] == [(n, p) for n, p, _, _ in expected]
    for channel, (_, _, want_times, want_values) in zip(first.channels, expected):
        assert channel.times.dtype == channel.values.dtype == np.float64
        assert not channel.times.flags.writeable and not channel.values.flags.writeable
        np.testing.assert_array_equal(channel.times, want_times)
        np.testing.assert_array_equal(channel.values, want_values)
    np.testing.assert_array_equal(second.channels[0].values, stored(file, translation)[kept])
    assert (first.duration, second.duration) == (3.0, 2.0)

    # One times array for every sampler of either animation that reads the shared input ...
    readers = [*first.channels[:4], second.channels[0]]
    assert all(channel.times is readers[0].times for channel in readers)
    assert first.channels[4].times is not readers[0].times
    # ... each sampler its own values, the two channels of one sampler the very same.
    assert first.channels[1].values is first.channels[2].values
    assert len({id(c.values) for c in first.channels}) == 4
    assert second.channels[0].values is not first.channels[0].values

    off = np.abs(norms - 1)
    assert [w for w in asset.warnings if w.startswith("animations")] == [
        "animations[0].samplers[0].input: 1 keys repeat the time of the key before; the first is kept",
        "animations[0].samplers[1].input: 1 keys repeat the time of the key before; the first is kept",
        f"animations[0].samplers[1].output: {int((off > 1e-3).sum())} rotation keys are not unit length "
        f"(off by up to {off.max():.3g}); normalised",
        "animations[0].samplers[2].input: 1 keys repeat the time of the key before; the first is kept",
        "animations[1].samplers[0].input: 1 keys repeat the time of the key before; the first is kept",
    ]


def test_a_shared_input_that_does_not_increase_fails_every_sampler_that_reads_it(tmp_path):
    file = File()
    shared = file.accessor(np.float32([[0.0], [1.0], [0.5], [2.0]]))
    own = file.accessor(OWN_TIMES[:, None])
    nan_rotations = ROTATIONS[:4].copy()
    nan_rotations[3, 0] = np.nan
    outputs = [file.accessor(a) for a in (TRANSLATIONS[:4], ROTATIONS[:4], nan_rotations, OWN_TRANSLATIONS)]
    file.animation(
        [
            (shared, outputs[0], "LINEAR"),
            (own, outputs[3], "LINEAR"),
            (shared, outputs[1], "STEP"),
            (shared, outputs[2], "LINEAR"),
        ],
        # Channel order, not sampler order, decides the order of the issues.
        [(2, 1, "rotation"), (1, 0, "translation"), (0, 1, "translation"), (3, 2, "rotation"), (2, 2, "rotation")],
    )
    file.animation([(shared, outputs[0], "LINEAR")], [(0, 2, "translation")])
    with pytest.raises(GltfValidationError) as caught:
        load_asset(file.save(tmp_path, "backward"))
    backward = "key times must increase: key 2 is at 0.5 after 1"
    assert caught.value.issues == [
        ("animations[0].samplers[2].input", backward),
        ("animations[0].samplers[0].input", backward),
        # Values that are not finite are named first, as for a sampler alone.
        ("animations[0].samplers[3]", "key times or values are not finite (NaN or infinity)"),
        ("animations[1].samplers[0].input", backward),
    ]
