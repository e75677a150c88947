"""``skinrender batch``: plan the manifest's work, run it with retries, report every job."""

from __future__ import annotations

import os
import shutil
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from skinrender.atomic import remove_stale_temporaries
from skinrender.batch.chunks import plan_work
from skinrender.batch.manifest import BatchJob, load_manifest
from skinrender.batch.work import FramesDone, JoinTask, RenderTask, TaskResult, WorkItem, group_by_model
from skinrender.errors import OptionError
from skinrender.job import ExistingPolicy
from skinrender.output.lock import remove_stale_locks
from skinrender.output.targets import parse_target
from skinrender.progress import ProgressLine

if TYPE_CHECKING:
    from skinrender.batch.dask_runner import DaskExecutor
    from skinrender.batch.local import LocalExecutor

# What the worker count weighs (local_workers), measured on the 2-core llvmpipe machine of
# benchmarks/RESULTS.md: what one more worker costs before it repays anything, by how it starts
# (batch.local.start_method: forked, its imports, GL context and the shader code llvmpipe compiles
# again in every process; spawned, a fresh interpreter as well), a job's own set-up, and a frame's
# cost per pixel (512x512 lit: about 0.05 s). There, a second spawned worker tied with one at 2
# stills (about 0.3 s of estimated work) and lost 5 % at 3; forked, it won 3 - 14 % at 2 stills,
# 0 - 8 % at 3 and 6 - 12 % at 4. Rough on purpose: they decide between one worker and more, not
# a schedule.
WORKER_START_SECONDS = {"fork": 0.15, "spawn": 0.35}
JOB_SECONDS = 0.1
PIXEL_SECONDS = 2e-7


@dataclass
class JobOutcome:
    """What happened to one job, summed over its chunks (and its join)."""

    frames: int = 0
    skipped: int = 0
    seconds: float = 0.0
    attempts: int = 0
    error: str | None = None
    warnings: tuple[str, ...] = ()  # what the loader repaired in the job's model (once, not per chunk)
    retried_after: list[str] = field(default_factory=list)  # the failures that were retried

    def add(self, result: TaskResult, attempt: int, output: bool = True) -> None:
        """Count ``result``; its frames only when they went to the job's ``output`` (a chunk of a
        video writes hidden frames: the join's result counts what the video holds)."""
        self.warnings += tuple(w for w in result.warnings if w not in self.warnings)
        if output:
            self.frames += result.frames
            self.skipped += result.skipped
        self.seconds += result.seconds
        self.attempts = max(self.attempts, attempt)
        if result.error is not None and self.error is None:
            self.error = result.error


@dataclass
class BatchReport:
    manifest: str
    jobs: list[BatchJob]
    outcomes: list[JobOutcome]
    seconds: float = 0.0

    @property
    def failed(self) -> list[int]:
        return [i for i, outcome in enumerate(self.outcomes) if outcome.error is not None]

    @property
    def exit_code(self) -> int:
        return 1 if self.failed else 0

    def to_json(self) -> dict:
        return {
            "manifest": self.manifest,
            "jobs_ok": len(self.jobs) - len(self.failed),
            "jobs_failed": len(self.failed),
            "seconds": round(self.seconds, 4),
            "jobs": [
                {
                    "job": job.source,
                    "model": job.model,
                    "anim": job.anim,
                    # a job that failed before any frame reached its output has none
                    "outputs": [job.output] if job.output and (outcome.frames or outcome.skipped) else [],
                    "frames": outcome.frames,
                    "skipped": outcome.skipped,
                    "seconds": round(outcome.seconds, 4),
                    "attempts": outcome.attempts,
                    "error": outcome.error,
                    "warnings": list(outcome.warnings),
                    "retried_after": list(outcome.retried_after),
                }
                for job, outcome in zip(self.jobs, self.outcomes)
            ],
        }


@dataclass
class BatchProgress:
    """Jobs and frames of a batch, drawn by one :class:`~skinrender.progress.ProgressLine`: frames
    over all jobs (so the ETA is the batch's), jobs done and failed, and the job that last
    reported frames."""

    line: ProgressLine = field(default_factory=lambda: ProgressLine("none"))
    frames_total: int = 0
    jobs_total: int = 0
    jobs_done: int = 0
    jobs_failed: int = 0
    labels: dict[int, str] = field(default_factory=dict)  # work item key -> its job's name
    _done: dict[int, int] = field(default_factory=dict)
    _current: str | None = None

    def frames(self, key: int, done: int) -> None:
        self._done[key] = done
        self._current = self.labels.get(key, self._current)
        self._draw()

    def job_finished(self, failed: bool) -> None:
        self.jobs_done += 1
        self.jobs_failed += failed
        self._draw()

    def close(self) -> None:
        self.line.close()

    def _draw(self) -> None:
        self.line.update(
            sum(self._done.values()),
            self.frames_total,
            job=self._current,
            jobs_done=self.jobs_done,
            jobs_total=self.jobs_total,
            jobs_failed=self.jobs_failed,
        )


def job_label(job: BatchJob) -> str:
    """How progress lines and messages name a job: its output's file name, else where it came from."""
    return os.path.basename(job.output.rstrip("/")) if job.output else job.source


def run_batch(
    manifest: str,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    chunk: int | None = None,
    retries: int = 1,
    existing: ExistingPolicy | None = None,
    progress: BatchProgress | None = None,
    gallery: str | None = None,
    allow_outside_outputs: bool = False,
    job_timeout: float | None = None,
    warn: Callable[[str], None] | None = None,
) -> BatchReport:
    """Render every job of ``manifest``; a job that fails is reported, the others still run.

    Parameters
    ----------
    manifest : str
        A .toml or .json manifest (see :mod:`skinrender.batch.manifest`).
    workers : int, optional
        Local worker processes (default: one per core), at most one per core and one per group
        of work (:func:`local_workers`). Ignored with ``scheduler``.
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running Dask scheduler to submit the work to.
    chunk : int, optional
        Split each job into frame ranges of at most this many frames.
    retries : int
        How often a failed task is tried again.
    existing : "refuse", "overwrite", "skip" or None
        Overrides each job's policy for outputs that exist.
    gallery : str, optional
        A folder to write the review gallery of every job into, once all have run
        (:func:`skinrender.review.write_batch_gallery`). A gallery already there is replaced
        with ``existing="overwrite"``, and with ``"skip"`` (a resumed batch) when skinrender
        wrote it (:func:`skinrender.review.gallery.made_here`); otherwise it is refused.
    allow_outside_outputs : bool
        Accept outputs outside the manifest's folder (see :mod:`skinrender.batch.manifest`).
    job_timeout : float, optional
        Seconds a job (or chunk) may run before it fails as timed out and its worker is stopped
        (default: :func:`~skinrender.batch.work.time_allowed`'s, which grows with its frames).
    warn : callable, optional
        Called with each warning about the batch's settings (``workers`` lowered).

    Raises
    ------
    OptionError, InputError
        The manifest is invalid (nothing has been rendered).
    """
    if gallery is not None:
        from skinrender.review import check_gallery_free

        # before anything renders; a resumed batch refreshes the gallery it made
        check_gallery_free(gallery, existing == "overwrite", refresh=existing == "skip")
    started = time.perf_counter()
    if retries < 0:
        raise OptionError(f"--retries {retries}: must be 0 or more")
    if workers is not None and workers < 1:
        raise OptionError(f"--workers {workers}: at least one worker is needed")
    if job_timeout is not None and not job_timeout > 0:
        raise OptionError(f"--job-timeout {job_timeout:g}: must be more than 0 seconds")
    # One local worker starts now, so that its start-up (interpreter, imports, the studio light)
    # overlaps with planning, which reads every model's nodes, skins and clips; the others join once the work is known.
    local = _start_local_worker(job_timeout) if scheduler is None else None
    try:
        jobs = load_manifest(manifest, allow_outside_outputs=allow_outside_outputs)
        tasks, joins, known = plan_work(jobs, chunk, existing)
        count, lowered = (
            local_workers(workers, tasks, WORKER_START_SECONDS[local.start_method])
            if tasks and local is not None
            else (0, None)
        )
        if lowered is not None and warn is not None:
            warn(lowered)  # before the progress line is drawn
    except BaseException:
        if local is not None:
            local.close(wait=False)  # it holds no work: stop it at once
        raise
    outcomes = [JobOutcome() for _ in jobs]
    for index, result in known.items():
        outcomes[index].add(result, attempt=0)
    display = progress or BatchProgress()
    display.jobs_total = len(jobs)
    display.frames_total = sum(task.frames for task in tasks)
    items: list[WorkItem] = [*tasks, *joins.values()]
    display.labels = {item.key: job_label(jobs[item.job]) for item in items}
    for index in known:
        display.job_finished(outcomes[index].error is not None)
    if tasks:
        executor: DaskExecutor | LocalExecutor
        if local is not None:
            executor = local
            local.add_workers(count - 1)
        else:
            from skinrender.batch.dask_runner import DaskExecutor

            assert scheduler is not None  # no local worker is started only for a scheduler
            executor = DaskExecutor(scheduler, job_timeout)
        try:
            with executor:  # on an interruption its workers unwind: their writers remove their temporaries
                _execute(executor, tasks, joins, retries, outcomes, display)
        finally:
            # Every local worker has exited, interrupted or not: what a killed one left half-written,
            # or locked, is nobody's any more (a live process's files are left alone).
            for folder in sorted({parse_target(item.render.output.path).folder for item in items}):
                remove_stale_temporaries(folder)
                remove_stale_locks(folder)
            discard_chunks(joins)
    elif local is not None:
        local.close(wait=False)  # nothing to render (every job failed to plan, or was kept)
    display.close()
    report = BatchReport(manifest, jobs, outcomes, seconds=time.perf_counter() - started)
    if gallery is not None:
        from skinrender.review import write_batch_gallery

        write_batch_gallery(report, gallery, overwrite=existing == "overwrite", refresh=existing == "skip")
    return report


def _start_local_worker(job_timeout: float | None) -> LocalExecutor:
    from skinrender.batch.local import LocalExecutor

    return LocalExecutor(1, job_timeout)


def cores() -> int:
    """The cores this process may run on (its CPU affinity, where the system has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0)) or 1
    return os.cpu_count() or 1


def local_workers(workers: int | None, tasks: list[RenderTask], start_seconds: float) -> tuple[int, str | None]:
    """How many local workers to start for ``tasks``, and the warning when ``workers`` is lowered.

    Each worker holds a GL context and a model, so more workers than cores only compete for them,
    and more than there are groups of work (:func:`~skinrender.batch.work.group_by_model`) idle.
    Each also pays its start-up before its first frame (``start_seconds``: WORKER_START_SECONDS
    of how it starts), which only work it takes off the others can repay: so no more workers than
    :func:`work_seconds` holds start-ups, and one when the whole batch is smaller than one start-up.
    """
    machine = cores()
    wanted = workers or machine
    groups = len(group_by_model(tasks, min(wanted, machine)))
    work = work_seconds(tasks)
    worth = max(1, int(work / start_seconds))
    count = max(1, min(wanted, machine, groups, worth))
    if workers is None or count == workers:
        return count, None
    cores_text = f"{machine} core" + "s" * (machine != 1)
    groups_text = f"{groups} job group" + "s" * (groups != 1)
    work_text = (
        f", about {work:.1f} s of work for {start_seconds:g} s of start-up per worker"
        if worth < min(wanted, machine, groups)
        else ""
    )
    return count, f"--workers {workers} lowered to {count} ({cores_text}, {groups_text}{work_text})"


def work_seconds(tasks: list[RenderTask]) -> float:
    """A rough estimate of the seconds one warm worker takes for ``tasks``: JOB_SECONDS per task
    (model, camera, writer) and PIXEL_SECONDS per pixel of each frame (render, readback, encode)."""
    return sum(
        JOB_SECONDS + task.frames * task.render.image.width * task.render.image.height * PIXEL_SECONDS for task in tasks
    )


def discard_chunks(joins: dict[int, JoinTask]) -> None:
    """Remove the hidden chunk frames of every chunked video (a join that succeeded has removed its
    own already; the others failed or were interrupted), so that a batch leaves no temporary files."""
    for join in joins.values():
        shutil.rmtree(parse_target(join.frames_pattern).folder, ignore_errors=True)


def _execute(
    executor,
    tasks: list[RenderTask],
    joins: dict[int, JoinTask],
    retries: int,
    outcomes: list[JobOutcome],
    display: BatchProgress,
) -> None:
    """Submit ``tasks``, retry failures, start each video's join once all its chunks are done."""
    items: dict[int, WorkItem] = {task.key: task for task in tasks}
    left = Counter(task.job for task in tasks)  # items of each job not finished yet
    for job in joins:
        left[job] += 1
    for group in group_by_model(tasks, executor.workers):
        executor.submit(group)
    outstanding = len(tasks)
    while outstanding:
        event = executor.next_event()
        if isinstance(event, FramesDone):
            display.frames(event.key, event.done)
            continue
        item = items[event.key]
        if event.failure in ("crash", "timeout"):
            # Its worker is gone: what it left half-written or locked is nobody's (a retry rewrites it).
            folder = parse_target(item.render.output.path).folder
            remove_stale_temporaries(folder)
            remove_stale_locks(folder)
        if event.retryable and item.attempt <= retries:
            outcomes[item.job].retried_after.append(f"attempt {item.attempt}: {event.error}")
            items[item.key] = item.retried()
            display.frames(item.key, 0)
            executor.submit([items[item.key]])
            continue
        outstanding -= 1
        outcome = outcomes[item.job]
        outcome.add(event, item.attempt, output=not (isinstance(item, RenderTask) and item.job in joins))
        left[item.job] -= 1
        if isinstance(item, RenderTask):
            display.frames(item.key, event.frames + event.skipped)
        join = joins.get(item.job)
        if join is not None and left[item.job] == 1 and isinstance(item, RenderTask):
            if outcome.error is None:
                items[join.key] = join
                executor.submit([join])
                outstanding += 1
                continue
            left[item.job] = 0  # a chunk failed for good: the video cannot be joined
        if left[item.job] == 0:
            display.job_finished(outcome.error is not None)
