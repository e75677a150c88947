"""Sample animation clips into local poses, all frames in one numpy pass per channel group.

Contract (DESIGN.md section 3): before a channel's first key it holds the first value, after the
last key the last value. STEP holds the previous key (exactly at a key time: that key), LINEAR
lerps (slerp, shortest path, for rotations), CUBICSPLINE is Hermite with the in/out tangents
scaled by the key interval; interpolated rotations are normalised. Nodes a clip does not animate
keep their rest TRS and morph weights.

Channels are grouped by (path, interpolation, component count); ``np.searchsorted`` finds every
frame's key (once per group when its channels share key times, as exported clips usually do),
and the interpolation of a whole group is one set of array operations. Channels that share a
sampler (the loader gives them the very same ``times`` and ``values`` arrays) are checked and
interpolated once, and the result is copied to each of their nodes: 200 channels of one
2,000,000-key sampler cost one channel's work, not 200.
"""

from __future__ import annotations

import numpy as np

from skinrender.anim.pose import LocalPose
from skinrender.asset import Channel, Clip, Nodes
from skinrender.maths import quat

__all__ = ["clip_time", "rest_pose", "sample_clip"]

_TRS = ("translation", "rotation", "scale")
_WIDTH = {"translation": 3, "rotation": 4, "scale": 3}


def clip_time(t: np.ndarray | float, duration: float) -> np.ndarray:
    """Wrap times into one loop of a clip: ``[0, duration)``, also for negative ``t``.

    Parameters
    ----------
    t : (...) float64, seconds
    duration : float, the clip's max_time; 0 (a single-instant clip) maps every time to 0

    Returns
    -------
    (...) float64, in ``[0, duration)``; never NaN
    """
    t = np.asarray(t, dtype=np.float64)
    if not np.isfinite(duration) or duration < 0.0:
        raise ValueError(f"clip duration must be finite and >= 0, got {duration}")
    if duration == 0.0:
        return np.zeros_like(t)
    wrapped = np.mod(t, duration)
    # np.mod(-1e-20, d) rounds to d itself; that instant is the loop seam, i.e. 0.
    return np.where(wrapped >= duration, 0.0, wrapped)


def rest_pose(nodes: Nodes, frame_count: int) -> LocalPose:
    """The rest TRS and morph weights of every node, repeated over ``frame_count`` frames."""
    f = int(frame_count)
    return LocalPose(
        translation=np.repeat(nodes.translation[None].astype(np.float64), f, axis=0),
        rotation=np.repeat(nodes.rotation[None].astype(np.float64), f, axis=0),
        scale=np.repeat(nodes.scale[None].astype(np.float64), f, axis=0),
        weights=np.repeat(nodes.rest_weights[None].astype(np.float64), f, axis=0),
        animated=np.zeros(nodes.count, dtype=bool),
    )


def _channel_width(channel: Channel, nodes: Nodes, where: str) -> int:
    """Return the channel's component count C after checking its node against the node table."""
    if not 0 <= channel.node < nodes.count:
        raise ValueError(f"{where}: node {channel.node} out of range (the asset has {nodes.count} nodes)")
    return int(nodes.weight_count[channel.node]) if channel.path == "weights" else _WIDTH[channel.path]


def _check_keys(channel: Channel, width: int, where: str) -> None:
    """Check the channel's keys: strictly increasing (K,) times and values of the shape its
    interpolation and width C need."""
    times, values = channel.times, channel.values
    if times.ndim != 1 or times.shape[0] == 0:
        raise ValueError(f"{where}: times must be a non-empty (K,) array, got shape {times.shape}")
    if times.shape[0] > 1 and not np.all(np.diff(times) > 0.0):
        raise ValueError(f"{where}: key times must be strictly increasing")
    cubic = channel.interpolation == "CUBICSPLINE"
    expected = (times.shape[0], 3, width) if cubic else (times.shape[0], width)
    if values.shape != expected:
        raise ValueError(
            f"{where}: {channel.interpolation} {channel.path} values must have shape {expected}, got {values.shape}"
        )


def _bracket(group: list[Channel], times: np.ndarray):
    """Every frame's bracketing keys for a group of channels.

    Returns values (stacked keys), step (index of the key at or before t, for STEP), lo and hi
    (the keys around t), t0 and t1 (their times), all broadcastable to (F, G). Exporters usually
    key every channel of a clip at the same times; then one search serves the whole group and
    the values gather as (K, G, ...) blocks, which is several times faster than per-channel keys.
    """
    first_times = group[0].times
    if all(c.times.shape == first_times.shape and np.array_equal(c.times, first_times) for c in group):
        values = np.stack([c.values for c in group], axis=1)  # (K, G, ...)
        last = first_times.shape[0] - 1
        before = np.searchsorted(first_times, times, side="right") - 1
        step = np.clip(before, 0, last)
        lo = np.clip(before, 0, max(last - 1, 0))
        hi = np.minimum(lo + 1, last)
        return values, step, lo, hi, first_times[lo][:, None], first_times[hi][:, None]
    counts = np.array([c.times.shape[0] for c in group])
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    key_times = np.concatenate([c.times for c in group])
    values = np.concatenate([c.values for c in group])  # (sum K, ...), indexed by (F, G)
    last = counts - 1
    # Index of the last key <= t (side="right": exactly at a key time, that key); -1 before the first.
    before = np.stack([np.searchsorted(c.times, times, side="right") - 1 for c in group], axis=1)
    step = first + np.clip(before, 0, last)
    lo = first + np.clip(before, 0, np.maximum(last - 1, 0))
    hi = np.minimum(lo + 1, first + last)
    return values, step, lo, hi, key_times[lo], key_times[hi]


def _interpolate(group: list[Channel], times: np.ndarray, path: str, interpolation: str) -> np.ndarray:
    """Sample a group of channels that share path, interpolation and width: (F, G, C) float64."""
    values, step, lo, hi, t0, t1 = _bracket(group, times)
    if interpolation == "STEP":
        return values[step]
    span = np.broadcast_to(t1 - t0, (times.shape[0], len(group)))
    with np.errstate(invalid="ignore", divide="ignore"):
        alpha = np.where(span > 0.0, np.clip((times[:, None] - t0) / span, 0.0, 1.0), 0.0)
    if interpolation == "LINEAR":
        a, b = values[lo], values[hi]
        if path == "rotation":
            return quat.slerp(a, b, alpha)
        s = alpha[..., None]
        a *= 1.0 - s  # (1 - s) * a + s * b in place: a and b are fresh gathers
        b *= s
        a += b
        return a
    # CUBICSPLINE: values are [in-tangent, value, out-tangent]; tangents are per second.
    s = alpha[..., None]
    s2, s3 = s * s, s * s * s
    dt = span[..., None]
    p0, m0 = values[lo][..., 1, :], values[lo][..., 2, :] * dt
    p1, m1 = values[hi][..., 1, :], values[hi][..., 0, :] * dt
    out = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1
    return quat.normalize(out) if path == "rotation" else out


def sample_clip(clip: Clip, nodes: Nodes, local_times: np.ndarray) -> LocalPose:
    """Local pose of every node at each clip-local time.

    Parameters
    ----------
    clip : Clip, channels target sorted node indices
    nodes : Nodes, supplies the rest TRS and morph weights of unanimated properties
    local_times : (F,) float64, clip-local seconds (see `clip_time`); not wrapped here

    Returns
    -------
    LocalPose
        translation (F, N, 3), rotation (F, N, 4), scale (F, N, 3), weights (F, W), all float64;
        ``animated`` marks nodes with a translation, rotation or scale channel.
    """
    times = np.asarray(local_times, dtype=np.float64)
    if times.ndim != 1:
        raise ValueError(f"local_times must have shape (F,), got {times.shape}")
    if not np.all(np.isfinite(times)):
        raise ValueError(f"clip {clip.name!r}: local_times contain NaN or infinity")
    # (path, interpolation, width) -> the group's distinct samplers (sampler -> its index, and one
    # channel standing for each), and for every channel in clip order its node and sampler index.
    groups: dict[tuple[str, str, int], tuple[dict[tuple[int, int], int], list[Channel], list[int], list[int]]] = {}
    for i, channel in enumerate(clip.channels):
        where = f"clip {clip.name!r} channel {i}"
        width = _channel_width(channel, nodes, where)
        index, samplers, node_list, which = groups.setdefault(
            (channel.path, channel.interpolation, width), ({}, [], [], [])
        )
        shared = (id(channel.times), id(channel.values))  # the very same arrays: the same sampler
        if shared not in index:
            _check_keys(channel, width, where)
            index[shared] = len(samplers)
            samplers.append(channel)
        node_list.append(channel.node)
        which.append(index[shared])

    pose = rest_pose(nodes, times.shape[0])
    targets = {"translation": pose.translation, "rotation": pose.rotation, "scale": pose.scale}
    for (path, interpolation, width), (_, samplers, node_list, which) in groups.items():
        sampled = _interpolate(samplers, times, path, interpolation)  # (F, S, C)
        values = sampled if len(samplers) == len(which) else sampled[:, which]  # (F, G, C)
        node = np.array(node_list)
        if path in targets:
            targets[path][:, node] = values
            pose.animated[node] = True
        elif width > 0:
            columns = nodes.weight_offset[node][:, None] + np.arange(width)
            pose.weights[:, columns] = values
    return pose
