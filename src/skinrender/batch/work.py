"""The units of work a batch hands to its workers, and what comes back.

Everything here is a plain frozen dataclass so it pickles to local worker processes and to Dask
workers alike.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

from skinrender.job import RenderJob

# The default time a work item may take before it counts as stuck: generous, and growing with its
# frames so that no long job that used to finish is cut short (a stuck one still ends).
TIMEOUT_BASE_SECONDS = 600.0
TIMEOUT_SECONDS_PER_FRAME = 30.0
PIECES_PER_WORKER = 3  # groups per worker that group_by_model aims for, where a model's items allow


@dataclass(frozen=True)
class RenderTask:
    """Render one job, or one chunk of it (``render.time.frame_range``).

    key : unique among the batch's work items; job : index into the batch's job list.
    """

    key: int
    job: int
    render: RenderJob
    attempt: int = 1

    @property
    def model(self) -> str | None:
        return self.render.model

    @property
    def frames(self) -> int:
        spans = self.render.time.frame_range
        assert spans is not None, "plan_work gives every task its frame range"
        count = 0
        for first, last in spans:
            assert last is not None, "plan_work gives every task closed spans"
            count += last - first + 1
        return count

    def retried(self) -> RenderTask:
        """The next attempt. It owns the frames of its range that earlier attempts left: planning
        found none there (a "refuse" job with outputs fails before rendering), and the output lock
        kept other runs out, so a "refuse" retry rewrites them instead of refusing its own work."""
        output = self.render.output
        if output.existing == "refuse":
            output = replace(output, existing="overwrite")
        return replace(self, attempt=self.attempt + 1, render=replace(self.render, output=output))


@dataclass(frozen=True)
class JoinTask:
    """Encode the PNG frames ``first..last`` of ``frames`` (a pattern) into ``render``'s video;
    ``front``: the frame it records as facing the model's front (:mod:`skinrender.output.front`)."""

    key: int
    job: int
    render: RenderJob
    frames_pattern: str
    first: int
    last: int
    front: int | None = None
    attempt: int = 1

    @property
    def model(self) -> str | None:
        return None  # needs no model and no GL context

    @property
    def frames(self) -> int:
        return 0  # its frames were counted when they were rendered

    def retried(self) -> JoinTask:
        return replace(self, attempt=self.attempt + 1)


WorkItem = RenderTask | JoinTask


@dataclass(frozen=True)
class TaskResult:
    """What one work item did: frames rendered and skipped (existing), seconds, or why it failed.

    ``failure`` classifies an error: "input" (the job's own bad input or a refused output: the
    same every time, never retried), "timeout" (it ran past its time and its worker was stopped:
    not retried, a stuck job would only hold the batch up again), "crash" (the worker process
    died), "memory", "render", "output", "internal" (a bug); None for an unclassified error
    (retried).
    """

    key: int
    frames: int = 0
    skipped: int = 0
    seconds: float = 0.0
    error: str | None = None
    warnings: tuple[str, ...] = ()  # what the loader repaired or ignored in the model
    failure: str | None = None

    @property
    def retryable(self) -> bool:
        return self.error is not None and self.failure not in ("input", "timeout")


@dataclass(frozen=True)
class FramesDone:
    """Progress inside a work item: ``done`` of its frames are written."""

    key: int
    done: int


def time_allowed(item: WorkItem, job_timeout: float | None) -> float:
    """Seconds ``item`` may run: ``job_timeout`` (``--job-timeout``) for every job or chunk, else
    TIMEOUT_BASE_SECONDS plus TIMEOUT_SECONDS_PER_FRAME for each frame it renders or joins."""
    if job_timeout is not None:
        return job_timeout
    frames = item.last - item.first + 1 if isinstance(item, JoinTask) else item.frames
    return TIMEOUT_BASE_SECONDS + TIMEOUT_SECONDS_PER_FRAME * frames


def group_by_model(items: Sequence[WorkItem], workers: int) -> list[list[WorkItem]]:
    """Groups that a worker runs one after another, loading each group's model once.

    One group per model; with several workers, while there are fewer than PIECES_PER_WORKER
    groups per worker, the largest group is halved: the jobs (or chunks) of a few long models
    spread over every worker, and a worker that finishes early takes another piece instead of
    idling while another still holds a queue. Models come largest first, each model's pieces
    together, so a worker that takes two pieces of a model in a row loads it once.
    """
    by_model: dict[str | None, list[WorkItem]] = {}
    for item in items:
        by_model.setdefault(item.model, []).append(item)
    pieces = {model: [group] for model, group in by_model.items()}
    wanted = workers * PIECES_PER_WORKER if workers > 1 else 1
    while sum(len(p) for p in pieces.values()) < wanted:
        model, biggest = max(
            ((m, g) for m, groups in pieces.items() for g in groups), key=lambda mg: len(mg[1]), default=(None, [])
        )
        if len(biggest) < 2:
            break
        half = len(biggest) // 2
        at = next(i for i, g in enumerate(pieces[model]) if g is biggest)
        pieces[model][at : at + 1] = [biggest[:half], biggest[half:]]
    frames = {model: sum(item.frames for item in group) for model, group in by_model.items()}
    order = sorted(pieces, key=lambda model: -frames[model])
    return [piece for model in order for piece in sorted(pieces[model], key=lambda g: -sum(i.frames for i in g))]
