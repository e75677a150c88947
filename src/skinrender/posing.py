"""A model's timeline: resolved from its spec or file, and evaluated to world matrices over frames."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from skinrender.anim.entries import cycle_seconds
from skinrender.anim.hierarchy import local_to_model
from skinrender.anim.rootmotion import body_joint, figure_root, pin_root, skin_joint_named
from skinrender.anim.sample import rest_pose
from skinrender.anim.timeline import ClipStates, Timeline, evaluate_timeline
from skinrender.asset import Asset
from skinrender.errors import AnimationNotFoundError, OptionError
from skinrender.job import RenderJob
from skinrender.limits import Limits
from skinrender.options import RootMotion
from skinrender.timeline_spec import timeline_from_option

__all__ = ["held_joint", "job_timeline", "resolve_timeline", "timeline_length", "world_poses"]


def resolve_timeline(
    asset: Asset,
    spec: str | None,
    *,
    root_motion: RootMotion | None = None,
    root_joint: str | None = None,
    retarget: str | None = None,
    source_up: str | None = None,
    limits: Limits | None = None,
) -> Timeline:
    """A timeline spec or file; None plays the first clip.

    ``root_motion`` None keeps what the timeline file says (else "keep"); "keep" or "in-place"
    overrides it. ``root_joint`` (a skin joint's name) overrides the file's ``root_joint`` and the
    rule (OptionError when no skin joint has that name). ``retarget`` (None: auto) says how clips
    of other rigs play: auto, names or a role map file; ``source_up`` (``+y``, ``-z``, ...) is the
    up axis of their rigs (None: +Y for glTF, found for BVH). ``limits`` bound loading clips from other
    files (the model's limits).
    """
    if not asset.clips and spec is None:
        return Timeline(entries=())
    try:
        timeline = timeline_from_option(
            spec if spec is not None else "#0", asset, limits=limits, retarget=retarget or "auto", source_up=source_up
        )
    except AnimationNotFoundError as exc:
        if asset.clips or exc.path != asset.path:
            raise
        # A model without clips of its own plays clips of other files only.
        raise OptionError(
            f"{asset.path}: has no animations, so {{anim}} and {{timeline}} can only name clips of other files",
            names=("anim", "timeline"),
        ) from None
    if root_motion is not None:
        timeline = replace(timeline, root_motion=root_motion)
    if root_joint is not None:
        try:
            timeline = replace(timeline, root_joint=skin_joint_named(asset.nodes, asset.skins, root_joint))
        except ValueError as exc:
            raise OptionError(f"{asset.path}: {exc}", option="root_joint", value=root_joint) from None
    if timeline.root_motion == "in-place" and timeline.root_joint is None:
        timeline = replace(timeline, root_joint=body_joint(asset))  # found once, not per chunk of frames
    return timeline


def job_timeline(asset: Asset, job: RenderJob) -> Timeline:
    """``job``'s timeline on ``asset`` with every timeline setting of the job: the one place that
    reads them, for render, pose, dry runs and manifests alike."""
    return resolve_timeline(
        asset,
        job.timeline,
        root_motion=job.root_motion,
        root_joint=job.root_joint,
        retarget=job.retarget,
        source_up=job.source_up,
        limits=job.limits,
    )


def held_joint(asset: Asset, timeline: Timeline) -> int | None:
    """Sorted index of the joint in-place root motion holds: the timeline's, else the body's joint
    (None for a model without skins)."""
    return timeline.root_joint if timeline.root_joint is not None else body_joint(asset)


def timeline_length(asset: Asset, timeline: Timeline) -> float:
    """Seconds a render covers by default: one pass of a single clip's range (there and back for
    pingpong), else up to the end of the last entry's first pass."""
    if not timeline.entries:
        return 0.0
    last = timeline.entries[-1]
    seconds = cycle_seconds(last, timeline.clips[last.clip])
    return seconds if len(timeline.entries) == 1 else last.start + seconds


def world_poses(
    asset: Asset, timeline: Timeline, times: np.ndarray
) -> tuple[np.ndarray, np.ndarray, ClipStates | None]:
    """World matrices (F, N, 4, 4), flat morph weights (F, W) and clip states at ``times``.

    An empty timeline (a model without animations) holds the rest pose. In-place root motion is
    applied here, so rendering, pose files and the auto camera's bounds all see it."""
    if not timeline.entries:
        pose = rest_pose(asset.nodes, len(times))
        return local_to_model(asset.nodes, pose), pose.weights, None
    pose, states = evaluate_timeline(timeline, asset.nodes, times)
    world = local_to_model(asset.nodes, pose)
    if timeline.root_motion == "in-place" and (root := held_joint(asset, timeline)) is not None:
        reference, _ = evaluate_timeline(timeline, asset.nodes, times, at_first_key=True)
        figure = figure_root(asset.nodes, asset.skins, root)
        world = pin_root(world, local_to_model(asset.nodes, reference), asset.nodes, root, figure)
    return world, pose.weights, states
