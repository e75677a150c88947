"""Animations -> Clips: float64 key times and values, repaired with a warning where that is safe.

A file's samplers are decoded and checked together, not one by one: real files have thousands of
samplers of a few dozen keys each, so numpy calls per sampler would cost far more than their data.

- Each distinct input accessor is decoded and checked once (finite, increasing, not negative,
  repeated times), and every sampler that reads it shares its times array; mocap exports give
  hundreds of samplers one input.
- The outputs of one layout (CUBICSPLINE or not, components per key, rotation or not) are joined
  into one float64 array, checked and normalised in one pass; each sampler's values are a slice of it.

Issues and warnings still come out per sampler, in channel order, with the texts a sampler checked
alone gives.
"""

from __future__ import annotations

import numpy as np

from skinrender.asset import Channel, Clip, Interpolation, Path, frozen_array
from skinrender.gltf.accessors import TYPE_SIZES, AccessorReader
from skinrender.gltf.schema import Issues

__all__ = ["build_clips"]

ROTATION_TOLERANCE = 1e-3
NOT_FINITE = "key times or values are not finite (NaN or infinity)"


def build_clips(
    root: dict, reader: AccessorReader, sorted_index: np.ndarray, issues: Issues, warnings: list[str]
) -> tuple[Clip, ...]:
    """Build every animation (validated: sampler indices and output counts are consistent).

    Parameters
    ----------
    sorted_index : (N,) int32, sorted index of each glTF node
    issues, warnings : appended to
    """
    animations = root.get("animations", [])
    if not animations:
        return ()
    accessors = root["accessors"]
    node_of = sorted_index.tolist()
    inputs = _Inputs()
    layouts: dict[tuple[bool, int, bool], _Outputs] = {}
    # Channels of one animation that share a sampler (or samplers that share their input and output
    # accessors and interpolation) share its decoded keys, the very same arrays, so that sampling
    # evaluates them once for all those channels (anim.sample):
    # (animation, input, output, interpolation, rotation) -> its number in `samplers`.
    numbers: dict[tuple[int, int, int, str, bool], int] = {}
    samplers: list[tuple[str, int, _Outputs, int]] = []  # JSON path, input slot, layout, slot there
    listed: list[
        list[tuple[int, int, Path, Interpolation]]
    ] = []  # per animation: (sampler number, node, path, interpolation)
    for a, anim in enumerate(animations):
        channels = []
        for channel in anim["channels"]:  # loop over channels, not keys
            s = channel["sampler"]
            sampler = anim["samplers"][s]
            interpolation = sampler.get("interpolation", "LINEAR")
            target = channel["target"]
            path = target["path"]
            rotation = path == "rotation"  # rotations are normalised
            key = (a, sampler["input"], sampler["output"], interpolation, rotation)
            number = numbers.get(key)
            if number is None:
                number = numbers[key] = len(samplers)
                # Input, then output, sampler by sampler: a bad accessor raises where it always did.
                keys = accessors[sampler["input"]]["count"]
                t = inputs.add(reader, sampler["input"], keys)
                cubic = interpolation == "CUBICSPLINE"
                out = accessors[sampler["output"]]
                width = out["count"] * TYPE_SIZES[out["type"]] // (keys * (3 if cubic else 1))
                layout = layouts.get((cubic, width, rotation))
                if layout is None:
                    layout = layouts[cubic, width, rotation] = _Outputs(cubic, width, rotation)
                j = layout.add(reader.read_flat(sampler["output"]), t, keys)
                samplers.append((f"animations[{a}].samplers[{s}]", t, layout, j))
            channels.append((number, node_of[target["node"]], path, interpolation))
        listed.append(channels)

    inputs.check()
    for layout in layouts.values():
        layout.check(inputs.keep)
    keyed = [_sampler_keys(inputs, layout, j, t, where, issues, warnings) for where, t, layout, j in samplers]

    clips = []
    for a, anim in enumerate(animations):
        built, ends = [], []
        for number, node, path, interpolation in listed[a]:
            found = keyed[number]
            if found is not None:
                built.append(
                    Channel(node=node, path=path, interpolation=interpolation, times=found[0], values=found[1])
                )
                ends.append(found[2])
        clips.append(Clip(a, anim.get("name") or f"animation_{a}", tuple(built), max(ends, default=0.0)))
    return tuple(clips)


def _sampler_keys(
    inputs: _Inputs, layout: _Outputs, j: int, t: int, where: str, issues: Issues, warnings: list[str]
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """The (times, values, last time) of one sampler, with its issues and warnings; None when it cannot be used."""
    if not inputs.finite[t] or not layout.finite[j]:
        issues.append((where, NOT_FINITE))
        return None
    if inputs.problem[t]:
        issues.append((f"{where}.input", inputs.problem[t]))
        return None
    if inputs.repeated[t]:
        warnings.append(
            f"{where}.input: {inputs.repeated[t]} keys repeat the time of the key before; the first is kept"
        )
    if layout.rotation:
        if layout.zero[j]:
            issues.append((f"{where}.output", f"{layout.zero[j]} rotation keys are zero quaternions"))
            return None
        if layout.off[j]:
            warnings.append(
                f"{where}.output: {layout.off[j]} rotation keys are not unit length "
                f"(off by up to {layout.worst[j]:.3g}); normalised"
            )
    return inputs.times[t], layout.values[j], inputs.last[t]


def _segments(counts: list[int]) -> np.ndarray:
    """Start of each of consecutive segments of these lengths (all at least 1, as ``reduceat`` needs)."""
    return np.concatenate(([0], np.cumsum(counts[:-1], dtype=np.intp)))


class _Inputs:
    """The distinct input accessors of a file: decoded once, checked together.

    After ``check``, per input slot: ``finite``; ``problem``, why the times cannot be used (not
    increasing, negative) or ""; ``repeated``, how many keys repeat the time before them; ``keep``,
    the keys that stay (None when all do); ``times``, the float64 times without the repeats (views
    of one read-only array) and ``last``, the last of them.
    """

    def __init__(self) -> None:
        self._slots: dict[int, int] = {}
        self._parts: list[np.ndarray] = []
        self._counts: list[int] = []

    def add(self, reader: AccessorReader, index: int, count: int) -> int:
        """The slot of accessors[index] (``count`` keys), decoding it if it is new."""
        slot = self._slots.get(index)
        if slot is None:
            slot = self._slots[index] = len(self._parts)
            self._parts.append(reader.read_flat(index))
            self._counts.append(count)
        return slot

    def check(self) -> None:
        """Check every input in one pass over their joined times; set the attributes above."""
        joined = np.concatenate(self._parts, dtype=np.float64)
        starts = _segments(self._counts)
        finite = np.logical_and.reduceat(np.isfinite(joined), starts)
        step = np.diff(joined)
        step[starts[1:] - 1] = np.inf  # from the last key of one input to the first of the next: not a step
        backward = np.flatnonzero(step < 0)
        where_backward = np.searchsorted(starts, backward, "right") - 1
        inputs_backward, first = np.unique(where_backward, return_index=True)
        problem = [
            "" if first_time >= 0 else f"first key time {first_time:.6g} is negative"
            for first_time in joined[starts].tolist()
        ]
        for i, b in zip(inputs_backward.tolist(), backward[first].tolist()):
            k = b + 1 - int(starts[i])
            problem[i] = f"key times must increase: key {k} is at {joined[b + 1]:.6g} after {joined[b]:.6g}"
        drop = np.concatenate([[False], step == 0])
        repeated = np.add.reduceat(drop, starts, dtype=np.intp)
        self.finite: list[bool] = finite.tolist()
        self.problem = problem
        self.repeated: list[int] = repeated.tolist()
        self.keep: list[np.ndarray | None] = [None] * len(self._parts)
        counts = self._counts
        if drop.any():
            kept = ~drop
            for i in np.flatnonzero(repeated).tolist():
                self.keep[i] = kept[starts[i] : starts[i] + counts[i]]
            joined = joined[kept]
            counts = (np.asarray(counts) - repeated).tolist()
        joined = frozen_array(joined)
        ends = np.cumsum(counts).tolist()
        self.times = [joined[end - n : end] for end, n in zip(ends, counts)]
        self.last: list[float] = joined[np.asarray(ends) - 1].tolist()


class _Outputs:
    """The output accessors of one layout: joined, checked and (rotations) normalised together.

    After ``check``, per slot: ``finite``; for rotations ``zero`` (keys that are zero quaternions),
    ``off`` (keys not of unit length) and ``worst`` (the largest distance from 1 of a key's
    length), counted over the keys that stay; ``values``, (K, C) or (K, 3, C) float64 without the
    keys whose times repeat (views of one read-only array).
    """

    def __init__(self, cubic: bool, width: int, rotation: bool) -> None:
        self.cubic, self.width, self.rotation = cubic, width, rotation
        self._parts: list[np.ndarray] = []
        self._inputs: list[int] = []
        self._counts: list[int] = []

    def add(self, part: np.ndarray, t: int, count: int) -> int:
        """Slot of a sampler's output, ``count`` keys whose times are input slot ``t``."""
        self._parts.append(part)
        self._inputs.append(t)
        self._counts.append(count)
        return len(self._parts) - 1

    def check(self, keep: list[np.ndarray | None]) -> None:
        """Check and normalise; ``keep`` of each input slot says which keys stay (``_Inputs``)."""
        shape = (-1, 3, self.width) if self.cubic else (-1, self.width)
        joined = np.concatenate(self._parts, dtype=np.float64).reshape(shape)
        counts = self._counts
        starts = _segments(counts)
        # Over the flat components, sampler by sampler: a reduction along each short key is slower.
        per_key = 3 * self.width if self.cubic else self.width
        self.finite: list[bool] = np.logical_and.reduceat(np.isfinite(joined).reshape(-1), starts * per_key).tolist()
        kept = [keep[t] for t in self._inputs]
        if any(k is not None for k in kept):
            joined = joined[np.concatenate([np.ones(n, bool) if k is None else k for k, n in zip(kept, counts)])]
            counts = [n if k is None else int(k.sum()) for k, n in zip(kept, counts)]
            starts = _segments(counts)
        if self.rotation:
            # The value part only for CUBICSPLINE: tangents are not unit.
            quats = joined[:, 1] if self.cubic else joined
            norms = np.linalg.norm(quats, axis=-1)
            off = np.abs(norms - 1)
            self.zero: list[int] = np.add.reduceat(norms == 0, starts, dtype=np.intp).tolist()
            self.off: list[int] = np.add.reduceat(off > ROTATION_TOLERANCE, starts, dtype=np.intp).tolist()
            self.worst: list[float] = np.maximum.reduceat(off, starts).tolist()
            quats /= norms[:, None]
        joined = frozen_array(joined)
        self.values = [joined[start : start + n] for start, n in zip(starts.tolist(), counts)]
