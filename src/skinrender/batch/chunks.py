"""Splitting jobs into frame-range chunks, and joining chunked video.

A chunk is the same RenderJob with ``time.frame_range`` set to part of the job's frames (the auto
camera frames the whole sequence whatever the range, so chunks agree). Image sequences need no
joining: each chunk writes its own frame files. A video cannot be appended to by several
processes, so its chunks write lossless PNG frames into a hidden folder beside the video, and a
join task encodes them, in order, with the job's own encoder settings. The PNGs hold exactly the
8-bit sRGB frames the renderer hands the video writer, so the result is the video a single
process would have made, frame for frame.
"""

from __future__ import annotations

import os
import shutil
import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from skinrender.batch.manifest import BatchJob
from skinrender.batch.work import JoinTask, RenderTask, TaskResult
from skinrender.camera import marked_frame
from skinrender.errors import InputFileError, OptionError, OutputError, OutputExistsError
from skinrender.image_decode import open_image, read_pixels
from skinrender.inputs import read_regular
from skinrender.job import ExistingPolicy, RenderJob
from skinrender.output.completeness import video_is_complete
from skinrender.output.targets import parse_target, plan_outputs
from skinrender.timing import FrameList

CHUNK_FRAME_NAME = "frame_%06d.png"


def chunk_spans(frames: Sequence[int], chunk: int | None) -> list[tuple[tuple[int, int], ...]]:
    """The frame_range of each chunk: runs of consecutive frames (inclusive), at most ``chunk``
    frames per chunk, covering ``frames`` once in order (None: one chunk)."""
    runs = frames.ranges if isinstance(frames, FrameList) else [frames]
    if chunk is not None and chunk < 1:
        raise OptionError(f"--chunk {chunk}: a chunk needs at least one frame")
    chunks: list[list[tuple[int, int]]] = [[]]
    room = chunk
    for run in runs:
        start = run[0]
        while start <= run[-1]:
            if room == 0:
                chunks.append([])
                room = chunk
            end = run[-1] if room is None else min(run[-1], start + room - 1)
            chunks[-1].append((start, end))
            if room is not None:
                room -= end - start + 1
            start = end + 1
    return [tuple(spans) for spans in chunks if spans]


def chunk_folder(video: str) -> str:
    """The hidden folder beside ``video`` that holds its chunks' frames until they are joined."""
    folder, name = os.path.split(video)
    return os.path.join(folder, f".{name}.chunks")


def plan_work(
    jobs: list[BatchJob], chunk: int | None, existing: ExistingPolicy | None
) -> tuple[list[RenderTask], dict[int, JoinTask], dict[int, TaskResult]]:
    """Render tasks for every runnable job, the join each chunked video waits for, and the
    results already known before rendering (jobs that failed to plan, videos kept by ``skip``).

    Parameters
    ----------
    jobs : list of BatchJob
    chunk : int or None
        Frames per chunk (None: one task per job).
    existing : "refuse", "overwrite", "skip" or None
        The batch's policy for existing outputs; None keeps each job's own (manifest) policy.

    Returns
    -------
    tasks : list of RenderTask
    joins : dict job index -> JoinTask
    known : dict job index -> TaskResult
    """
    tasks: list[RenderTask] = []
    joins: dict[int, JoinTask] = {}
    known: dict[int, TaskResult] = {}
    for index, job in enumerate(jobs):
        if job.error is not None:
            known[index] = TaskResult(key=-1, error=job.error)
            continue
        render = job.render
        assert render is not None  # parse_manifest leaves it None only with an error
        policy = existing or render.output.existing
        render = replace(render, output=replace(render.output, existing=policy))
        ranges = chunk_spans(job.frames, chunk)
        target = parse_target(render.output.path, frame_count=job.total, first_number=render.output.first_number)
        pattern = None
        if target.kind == "video" and len(ranges) > 1:
            try:
                complete = (
                    os.path.exists(target.path) and policy == "skip" and video_is_complete(target.path, job.frame_count)
                )
            except InputFileError as exc:  # a FIFO or a device at the video's name: this job's fault alone
                known[index] = TaskResult(key=-1, error=str(exc), failure="input")
                continue
            if complete:
                known[index] = TaskResult(key=-1, skipped=job.frame_count)
                continue
            if os.path.exists(target.path) and policy == "refuse":
                known[index] = TaskResult(
                    key=-1,
                    error=str(
                        OutputExistsError(
                            f"{target.path} exists; use --overwrite to replace it or --skip-existing to keep it"
                        )
                    ),
                )
                continue
            pattern = os.path.join(chunk_folder(target.path), CHUNK_FRAME_NAME)
            # The hidden frames are ours (left only by a batch killed before it could clean up):
            # keep them when resuming (skip), else render them again.
            frames_policy: ExistingPolicy = "skip" if policy == "skip" else "overwrite"
        elif policy == "refuse":
            # Refused now, before anything renders: then whatever a task finds in its range later
            # is its own earlier attempt's, which a retry may rewrite (RenderTask.retried).
            try:
                plan_outputs(target, job.frames, "refuse")
            except OutputExistsError as exc:
                known[index] = TaskResult(key=-1, error=str(exc), failure="input")
                continue
        for spans in ranges:
            part = replace(render, time=replace(render.time, frame_range=spans))
            if pattern is not None:
                part = replace(part, output=replace(part.output, path=pattern, existing=frames_policy))
            tasks.append(RenderTask(key=len(tasks), job=index, render=part))
        if pattern is not None:
            front = marked_frame(
                render.camera, job.frames, job.total, job.step, render.output.thumbnail_time
            )  # as one run
            joins[index] = JoinTask(
                key=-1, job=index, render=render, frames_pattern=pattern, first=job.first, last=job.last, front=front
            )
    offset = len(tasks)
    joins = {i: replace(join, key=offset + n) for n, (i, join) in enumerate(joins.items())}
    return tasks, joins, known


def join_video(task: JoinTask) -> TaskResult:
    """Encode the chunk frames of ``task`` into its video, then remove the hidden frame folder (the
    batch removes it too when a chunk or the join fails, or it is interrupted).

    Raises
    ------
    OutputError
        A chunk frame is missing or unreadable, or the encoder fails (the batch then removes the frames).
    """
    from skinrender.colour import parse_colour
    from skinrender.output import open_writer

    started = time.perf_counter()
    render: RenderJob = task.render
    frames = parse_target(task.frames_pattern)
    video = parse_target(render.output.path)
    image = render.image
    alpha = parse_colour(image.background)[3] < 1.0
    with open_writer(
        video,
        fps=render.time.fps,
        width=image.width,
        height=image.height,
        alpha=alpha,
        spec=render.output,
        frames=(task.first, task.last),
        count=task.last - task.first + 1,
        front=task.front,
    ) as writer:
        for index in range(task.first, task.last + 1):
            writer.write(index, _chunk_frame(video.path, frames.frame_path(index), render))
        writer.close()
    shutil.rmtree(frames.folder, ignore_errors=True)
    seconds = time.perf_counter() - started
    return TaskResult(key=task.key, frames=writer.published, skipped=writer.kept, seconds=seconds)


def _chunk_frame(video: str, path: str, render: RenderJob) -> np.ndarray:
    """Chunk frame ``path`` of ``video`` as (H, W, 4) uint8: a PNG of the job's size, opened as a
    regular file and decoded as PNG only (the folder is ours, but a file in it may have been swapped)."""

    def fail(reason: str) -> OutputError:
        return OutputError(f"{video}: cannot read chunk frame {path}: {reason}")

    try:
        data = read_regular(path, render.limits)
    except InputFileError as exc:
        raise fail(exc.reason) from exc
    size = (render.image.width, render.image.height)
    with open_image(data, ("PNG",), fail) as image:
        if image.size != size:
            raise fail(f"it is {image.width}x{image.height}, the job renders {size[0]}x{size[1]}")
        return read_pixels(image, fail, mode="RGBA")
