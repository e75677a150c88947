"""Animation in pure numpy: sample clips, blend by timeline and layers, pose the hierarchy, skin on the CPU.

Never imports moderngl, and reads no files: timelines are read by ``skinrender.timeline_spec``.
"""

from __future__ import annotations

from skinrender.anim.blend import mix_poses
from skinrender.anim.entries import TimelineEntry, blend_entries, entry_clip_times
from skinrender.anim.hierarchy import local_matrices, local_to_model, subtree_mask
from skinrender.anim.layers import Layer, apply_layer
from skinrender.anim.pose import LocalPose
from skinrender.anim.rootmotion import body_joint, pin_root
from skinrender.anim.sample import clip_time, rest_pose, sample_clip
from skinrender.anim.skin import joint_palette, morph, node_weights, skin_vertices
from skinrender.anim.timeline import ClipStates, Timeline, evaluate_timeline

__all__ = [
    "ClipStates",
    "Layer",
    "LocalPose",
    "Timeline",
    "TimelineEntry",
    "apply_layer",
    "blend_entries",
    "body_joint",
    "clip_time",
    "entry_clip_times",
    "evaluate_timeline",
    "joint_palette",
    "local_matrices",
    "local_to_model",
    "mix_poses",
    "morph",
    "node_weights",
    "pin_root",
    "rest_pose",
    "sample_clip",
    "skin_vertices",
    "subtree_mask",
]
