"""Animations -> Clips: float64 key times and values, repaired with a warning where that is safe."""

from __future__ import annotations

import numpy as np

from skinrender.asset import Channel, Clip, frozen_array
from skinrender.gltf.accessors import AccessorReader
from skinrender.gltf.schema import Issues

__all__ = ["build_clips"]

ROTATION_TOLERANCE = 1e-3


def build_clips(
    root: dict, reader: AccessorReader, sorted_index: np.ndarray, issues: Issues, warnings: list[str]
) -> tuple[Clip, ...]:
    """Build every animation (validated: sampler indices and output counts are consistent).

    Parameters
    ----------
    sorted_index : (N,) int32, sorted index of each glTF node
    issues, warnings : appended to
    """
    clips = []
    for a, anim in enumerate(root.get("animations", [])):
        channels = []
        # Channels that share a sampler (or samplers that share their input and output accessors
        # and interpolation) share its decoded keys, the very same arrays, so that sampling
        # evaluates them once for all those channels (anim.sample): key -> (times, values) or None (bad).
        samplers: dict[tuple[int, int, str, bool], tuple[np.ndarray, np.ndarray] | None] = {}
        for c, channel in enumerate(anim["channels"]):  # loop over channels, not keys
            built = _channel(root, reader, anim, a, c, channel, sorted_index, issues, warnings, samplers)
            if built is not None:
                channels.append(built)
        duration = max((float(ch.times[-1]) for ch in channels), default=0.0)
        clips.append(Clip(a, anim.get("name") or f"animation_{a}", tuple(channels), duration))
    return tuple(clips)


def _channel(root, reader, anim, a, c, channel, sorted_index, issues, warnings, samplers) -> Channel | None:
    s = channel["sampler"]
    sampler = anim["samplers"][s]
    interpolation = sampler.get("interpolation", "LINEAR")
    path = channel["target"]["path"]
    key = (sampler["input"], sampler["output"], interpolation, path == "rotation")  # rotations are normalised
    if key not in samplers:
        samplers[key] = _sampler_keys(reader, sampler, f"animations[{a}].samplers[{s}]", path, issues, warnings)
    if samplers[key] is None:
        return None
    times, values = samplers[key]
    return Channel(
        node=int(sorted_index[channel["target"]["node"]]),
        path=path,
        interpolation=interpolation,
        times=times,
        values=values,
    )


def _sampler_keys(reader, sampler, where, path, issues, warnings) -> tuple[np.ndarray, np.ndarray] | None:
    """The (times, values) of one sampler, checked and repaired; None when it cannot be used."""
    interpolation = sampler.get("interpolation", "LINEAR")
    times = reader.read(sampler["input"])[:, 0].astype(np.float64)
    values = reader.read(sampler["output"]).astype(np.float64)
    keys = len(times)
    width = values.size // (keys * (3 if interpolation == "CUBICSPLINE" else 1))
    values = values.reshape((keys, 3, width) if interpolation == "CUBICSPLINE" else (keys, width))

    if not np.isfinite(times).all() or not np.isfinite(values).all():
        issues.append((where, "key times or values are not finite (NaN or infinity)"))
        return None
    step = np.diff(times)
    if (step < 0).any():
        k = int(np.flatnonzero(step < 0)[0]) + 1
        issues.append(
            (f"{where}.input", f"key times must increase: key {k} is at {times[k]:.6g} after {times[k - 1]:.6g}")
        )
        return None
    if times[0] < 0:
        issues.append((f"{where}.input", f"first key time {times[0]:.6g} is negative"))
        return None
    duplicate = np.concatenate([[False], step == 0])
    if duplicate.any():
        warnings.append(
            f"{where}.input: {int(duplicate.sum())} keys repeat the time of the key before; the first is kept"
        )
        times, values = times[~duplicate], values[~duplicate]
    if path == "rotation":
        values = _unit_rotations(values, interpolation, where, issues, warnings)
        if values is None:
            return None
    return frozen_array(times), frozen_array(values)


def _unit_rotations(values, interpolation, where, issues, warnings) -> np.ndarray | None:
    """Normalise rotation keys (the value part only for CUBICSPLINE; tangents are not unit)."""
    keys = values[:, 1] if interpolation == "CUBICSPLINE" else values
    norms = np.linalg.norm(keys, axis=-1)
    if (norms == 0).any():
        issues.append((f"{where}.output", f"{int((norms == 0).sum())} rotation keys are zero quaternions"))
        return None
    off = np.abs(norms - 1) > ROTATION_TOLERANCE
    if off.any():
        worst = float(np.abs(norms - 1).max())
        warnings.append(
            f"{where}.output: {int(off.sum())} rotation keys are not unit length (off by up to {worst:.3g}); normalised"
        )
    values = values.copy()
    if interpolation == "CUBICSPLINE":
        values[:, 1] /= norms[:, None]
    else:
        values /= norms[:, None]
    return values
