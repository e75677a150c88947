"""A resolved timeline and its evaluation: base entries, then layers (DESIGN.md sections 4 and 4b).

Base semantics at time t: let k be the last entry with ``start <= t`` (the first entry if none).
If ``t < start_k + blend_k`` the pose is ``mix(pose_{k-1}(t), clip_k(t), ease((t - start_k) / blend_k))``,
where ``pose_{k-1}(t)`` is evaluated the same way; otherwise it is ``clip_k(t)``.

- A blend longer than the gap to the next entry is allowed: the next transition then starts from
  the live, still-blending pose (the crossfade in progress keeps running underneath it), so the
  motion stays continuous and no pose jumps.
- A blend on the first entry fades in from the rest pose: the rest pose holds before its start.
  Without a blend the first clip plays from any time, also before its start.

Layers then apply in order (``anim/layers.py``). Reading timelines from text and files is
``skinrender.timeline_spec``; this module only evaluates.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from skinrender.anim.entries import TimelineEntry, blend_entries
from skinrender.anim.layers import Layer, apply_layer
from skinrender.anim.pose import LocalPose
from skinrender.anim.sample import rest_pose, sample_clip
from skinrender.asset import Clip, Nodes
from skinrender.options import RootMotion

__all__ = [
    "ClipStates",
    "Layer",
    "Timeline",
    "TimelineEntry",
    "evaluate_timeline",
]


@dataclass(frozen=True)
class Timeline:
    """Everything a render plays, resolved against one model.

    entries : the base layer
    layers : applied above the base, in order
    clips : the clip table the entries index: the model's clips, then clips from other files
        remapped to this model's nodes (compared by the entries, not by value)
    root_motion : "keep" or "in-place" (section 4b)
    warnings : what was dropped on the way (channels of another file's clip with no node here)
    root_joint : sorted index of the joint in-place holds (``root_joint`` / ``--root-joint``);
        None: the body's joint (``anim.rootmotion.body_joint``)
    """

    entries: tuple[TimelineEntry, ...]
    layers: tuple[Layer, ...] = ()
    clips: tuple[Clip, ...] = field(default=(), compare=False, repr=False)
    root_motion: RootMotion = "keep"
    warnings: tuple[str, ...] = field(default=(), compare=False)
    root_joint: int | None = None


@dataclass(frozen=True)
class ClipStates:
    """What each entry contributes at each frame (for pose metadata and reports).

    local_time : (F, E) float64, the entry's clip-local time in seconds
    weight : (F, E) float64, the entry's effective weight in the base pose; with the rest pose's
        share (a first entry that fades in) each row sums to 1
    layers : per layer, the same for its entries; a weight includes the layer's weight and fade
    """

    local_time: np.ndarray
    weight: np.ndarray
    layers: tuple[tuple[np.ndarray, np.ndarray], ...] = ()


def _check(timeline: Timeline, times: np.ndarray) -> None:
    if times.ndim != 1 or not np.all(np.isfinite(times)):
        raise ValueError(f"times must be a finite (F,) array, got shape {times.shape}")
    if not timeline.entries:
        raise ValueError("timeline has no entries")
    for layer in timeline.layers:
        if not layer.entries:
            raise ValueError(f"layer {layer.name!r} has no entries")
    for entry in timeline.entries + tuple(e for layer in timeline.layers for e in layer.entries):
        if not 0 <= entry.clip < len(timeline.clips):
            raise ValueError(f"timeline entry refers to clip {entry.clip}, the timeline has {len(timeline.clips)}")


def evaluate_timeline(
    timeline: Timeline, nodes: Nodes, times: np.ndarray, *, at_first_key: bool = False
) -> tuple[LocalPose, ClipStates]:
    """The local pose of the whole stack at each time, and what each entry contributed.

    Each clip is sampled only on the frames where it shows in the final pose.

    Parameters
    ----------
    timeline : Timeline
    nodes : Nodes of the model the timeline was resolved against
    times : (F,) float64, timeline seconds
    at_first_key : every clip at its first key time, weights as at ``times`` (the reference pose
        of in-place root motion)

    Returns
    -------
    pose : LocalPose, (F, N, ...) float64
    states : ClipStates, (F, E) local times and effective weights
    """
    times = np.asarray(times, dtype=np.float64)
    _check(timeline, times)

    def sample(e: int, clip: Clip, at: np.ndarray) -> LocalPose:
        return sample_clip(clip, nodes, at)

    pose, local, weight = blend_entries(
        timeline.entries,
        timeline.clips,
        times,
        rest_pose(nodes, times.shape[0]),
        sample,
        fade_first=True,
        at_first_key=at_first_key,
    )
    layers = tuple(
        apply_layer(pose, layer, timeline.clips, nodes, times, at_first_key=at_first_key) for layer in timeline.layers
    )
    return pose, ClipStates(local_time=local, weight=weight, layers=layers)
