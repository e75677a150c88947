"""The gallery of a batch: one item per job of its report, with the job's settings and outcome."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from skinrender.camera import facing_frame
from skinrender.output.targets import parse_target
from skinrender.review.gallery import write_gallery
from skinrender.review.items import ReviewItem

__all__ = ["batch_items", "render_settings", "thumbnail_frame", "write_batch_gallery"]


def _shown(value: object) -> str:
    if isinstance(value, tuple):
        return ", ".join(_shown(v) for v in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


def render_settings(render: object, prefix: str = "") -> dict[str, str]:
    """Every set field of a (nested) settings dataclass such as a RenderJob, as ``{"image.width": "64"}``.

    Fields that are None (automatic or unset) are left out.
    """
    settings: dict[str, str] = {}
    for item in dataclasses.fields(render):  # type: ignore[arg-type]
        value = getattr(render, item.name)
        if value is None:
            continue
        if dataclasses.is_dataclass(value):
            settings.update(render_settings(value, f"{prefix}{item.name}."))
        else:
            settings[f"{prefix}{item.name}"] = _shown(value)
    return settings


def _files(job: Any) -> tuple[tuple[str, ...], tuple[int, ...]]:
    """The files a job wrote, its video or the frames of its range that exist, and the frame of the
    sequence each begins with."""
    output = job.render.output
    target = parse_target(output.path, frame_count=job.total or None, first_number=output.first_number)
    if target.kind == "video":
        return ((target.path,), (job.first,)) if os.path.isfile(target.path) else ((), ())
    found = [(target.frame_path(index), index) for index in range(job.first, job.last + 1)]
    found = [(path, index) for path, index in found if os.path.isfile(path)]
    return tuple(path for path, _ in found), tuple(index for _, index in found)


def thumbnail_frame(job: Any) -> int:
    """The frame of the sequence that stands for ``job`` (a BatchJob that has frames): the one at
    its ``thumbnail_time``, else a turntable's frame facing the model's front, else the first
    (:func:`skinrender.camera.facing_frame`); always one of the frames it renders."""
    render = job.render
    return facing_frame(render.camera, job.frames, job.total, job.step, render.output.thumbnail_time)


def batch_items(report: Any) -> list[ReviewItem]:
    """One :class:`ReviewItem` per job of a :class:`skinrender.batch.run.BatchReport`.

    The label is the job's output relative to the manifest's folder (its place in the manifest, with
    paths relative to that folder, when it failed before an output was known); settings are the render's own
    plus what the batch measured; warnings are the report's per-job ``warnings`` when it has them.
    A job that failed keeps its error; a job whose output is missing says so. Its thumbnail is
    its :func:`thumbnail_frame`.
    """
    items = []
    folder = os.path.dirname(os.path.abspath(report.manifest))
    for job, entry in zip(report.jobs, report.to_json()["jobs"]):
        outcome = {key: _shown(entry[key]) for key in ("frames", "skipped", "seconds", "attempts") if key in entry}
        settings = {"job": job.source, **outcome, **({} if job.render is None else render_settings(job.render))}
        files, starts = ((), ()) if job.render is None or not job.frames else _files(job)
        error = entry.get("error")
        if error is None and not files:
            error = "no output file found"
        if job.output is not None:
            label = Path(os.path.relpath(job.output, folder)).as_posix()
        else:
            label = job.source.replace(folder + os.sep, "")
        item = ReviewItem(label, files, settings, tuple(entry.get("warnings", ())), error)
        if files:
            item = replace(item, time=_shown_after(job, item.kind == "video", starts) * job.step, fps=1.0 / job.step)
        items.append(item)
    return items


def _shown_after(job: Any, video: bool, starts: tuple[int, ...]) -> int:
    """Frames after its first the item of ``job`` (files that begin at frames ``starts``) shows
    its :func:`thumbnail_frame` at: in the video, or the file of that frame of a sequence (the
    nearest, when some are missing)."""
    frame = thumbnail_frame(job)
    if video:
        return frame - starts[0]
    return int(np.argmin(np.abs(np.asarray(starts) - frame)))


def write_batch_gallery(report: Any, out_dir: str | Path, **layout: Any) -> Path:
    """Write the gallery of a batch's outputs into ``out_dir``; ``layout``: see :func:`write_gallery`."""
    return write_gallery(batch_items(report), out_dir, title=f"skinrender batch: {report.manifest}", **layout)
