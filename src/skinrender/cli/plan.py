"""What a job would do, without rendering: `skinrender ... --dry-run` and `skinrender batch --list`."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from skinrender.job import RenderJob
from skinrender.output.targets import parse_target
from skinrender.timing import FrameList


def describe_plan(name: str, plays: str | None, job: RenderJob, frames: Sequence[int], total: int) -> dict:
    """One job's plan as a dict: what it plays, which frames of how many, at which rate and size, into what."""
    target = parse_target(job.output.path, frame_count=total, first_number=job.output.first_number)
    runs = frames.ranges if isinstance(frames, FrameList) else [frames] if len(frames) else []
    plan: dict[str, Any] = {
        "job": name,
        "plays": plays,
        "frames": len(frames),
        "frame_ranges": [[r[0], r[-1]] for r in runs],
        "total": total,
        "fps": f"{job.time.fps:g}" if isinstance(job.time.fps, float) else str(job.time.fps),
        "size": f"{job.image.width}x{job.image.height}",
        "output": target.path,
        "kind": target.kind,
        "format": target.format,
    }
    if target.kind == "images" and runs:
        plan["files"] = [target.frame_path(runs[0][0]), target.frame_path(runs[-1][-1])]
    return plan


def format_plan(plan: dict) -> str:
    """One line: ``dancer: hip-hop, 60 frames (0-59 of 60) at 30 fps, 1280x720 -> frames/frame_%04d.png``."""
    spans = ",".join(str(a) if a == b else f"{a}-{b}" for a, b in plan["frame_ranges"])
    files = plan.get("files")
    shown = f" ({os.path.basename(files[0])} .. {os.path.basename(files[1])})" if files and files[0] != files[1] else ""
    frames = "1 frame" if plan["frames"] == 1 else f"{plan['frames']} frames"
    return (
        f"{plan['job']}: {plan['plays'] or 'first clip'}, {frames} ({spans} of {plan['total']}) at {plan['fps']} fps, "
        f"{plan['size']} -> {plan['output']}{shown}"
    )
