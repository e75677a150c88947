"""Animation in pure numpy: sample clips, blend by timeline, pose the hierarchy, skin on the CPU.

Never imports moderngl.
"""

from __future__ import annotations

from skinrender.anim.blend import mix_poses
from skinrender.anim.hierarchy import local_matrices, local_to_model
from skinrender.anim.pose import LocalPose
from skinrender.anim.sample import clip_time, rest_pose, sample_clip
from skinrender.anim.skin import joint_palette, morph, node_weights, skin_vertices
from skinrender.anim.timeline import (
    ClipStates,
    Timeline,
    TimelineEntry,
    evaluate_timeline,
    load_timeline_file,
    parse_timeline,
    resolve_clip,
    timeline_from_option,
)

__all__ = [
    "LocalPose",
    "ClipStates",
    "Timeline",
    "TimelineEntry",
    "clip_time",
    "rest_pose",
    "sample_clip",
    "mix_poses",
    "parse_timeline",
    "load_timeline_file",
    "timeline_from_option",
    "resolve_clip",
    "evaluate_timeline",
    "local_matrices",
    "local_to_model",
    "joint_palette",
    "node_weights",
    "morph",
    "skin_vertices",
]
