"""A worker's lasting state: one GL context and the model it is rendering, reused across tasks.

Creating a context and loading a model cost more than rendering a short job, so a worker keeps
both for as long as consecutive tasks need them (the batch hands a worker the tasks of one model
in a row).
"""

from __future__ import annotations

import os
import time
import traceback
from collections.abc import Callable
from typing import TYPE_CHECKING

from skinrender.batch.chunks import join_video
from skinrender.batch.work import JoinTask, RenderTask, TaskResult, WorkItem
from skinrender.errors import InputError, OptionError, OutputError, RenderError, SkinrenderError
from skinrender.job import RenderJob
from skinrender.options import whole_number

if TYPE_CHECKING:
    from skinrender.asset import Asset
    from skinrender.drawlist import DrawList
    from skinrender.renderer import RenderDevice

DEVICE_VARIABLE = "SKINRENDER_DEVICE"

Progress = Callable[[int, int], None]


def node_device(job: RenderJob) -> int | None:
    """The EGL device for ``job`` on this machine: the manifest's ``device``, else $SKINRENDER_DEVICE.

    Read where the job runs, not where the batch was submitted: on a cluster, each GPU node names
    its own device (the batch's counterpart of the CLI reading it for a single render).
    """
    if job.device is not None:
        return job.device
    value = os.environ.get(DEVICE_VARIABLE)
    if value is None:
        return None
    index = whole_number(value)
    if index is None:
        raise OptionError(f"{DEVICE_VARIABLE}={value!r}: expected a device index")
    return index


class WorkerSession:
    """Runs work items, keeping one RenderDevice and the last model between them. Close when done."""

    def __init__(self) -> None:
        self._device: RenderDevice | None = None
        self._model_key: tuple | None = None
        self._asset: Asset | None = None
        self._draw_list: DrawList | None = None

    def __enter__(self) -> WorkerSession:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def close(self) -> None:
        self._asset = self._draw_list = self._model_key = None
        self._release_device()

    def _release_device(self) -> None:
        if self._device is not None:
            self._device.close()
            self._device = None

    def execute(self, item: WorkItem, progress: Progress | None = None) -> TaskResult:
        """Run one item; a failure comes back as ``TaskResult.error`` (never raised) so the batch
        goes on. Only KeyboardInterrupt escapes."""
        started = time.perf_counter()
        try:
            if isinstance(item, JoinTask):
                return join_video(item)
            return self._render(item, progress)
        except SkinrenderError as exc:
            if isinstance(exc, RenderError):
                self._release_device()  # the driver may be in a bad state: start the next task afresh
            failure = "input" if isinstance(exc, InputError) else "output" if isinstance(exc, OutputError) else "render"
            seconds = time.perf_counter() - started
            return TaskResult(item.key, frames=exc.frames_published, seconds=seconds, error=str(exc), failure=failure)
        except MemoryError:
            self._asset = self._draw_list = self._model_key = None  # free what can be freed before the next task
            self._release_device()
            message = (
                "out of memory while rendering this job; lower --size or the frames per chunk "
                "(--limit max_pose_bytes=N), or run fewer workers"
            )
            return TaskResult(item.key, seconds=time.perf_counter() - started, error=message, failure="memory")
        except Exception:  # a bug: keep the traceback for the report
            self._release_device()
            message = "internal error (a bug; please report it):\n" + traceback.format_exc()
            return TaskResult(item.key, seconds=time.perf_counter() - started, error=message, failure="internal")

    def _render(self, task: RenderTask, progress: Progress | None) -> TaskResult:
        from skinrender.pipeline import run

        job = task.render
        asset, draw_list = self._model(job)
        report = run(job, device=self._device_for(job), progress=progress, asset=asset, draw_list=draw_list)
        return TaskResult(
            task.key, frames=report.frames, skipped=report.skipped, seconds=report.seconds, warnings=report.warnings
        )

    def _model(self, job: RenderJob) -> tuple[Asset, DrawList]:
        """The job's model and its draw list, kept while consecutive jobs use the same model (its
        meshes then stay uploaded in the device's renderer)."""
        from skinrender.drawlist import build_draw_list
        from skinrender.loading import load_model

        key = (job.model, job.limits)
        if key != self._model_key or self._asset is None or self._draw_list is None:
            self._asset = self._draw_list = self._model_key = None  # free the previous model before loading
            self._asset = load_model(job.model, job.limits)
            self._draw_list, self._model_key = build_draw_list(self._asset), key
        return self._asset, self._draw_list

    def open_device(self) -> None:
        """Open the GL context of a job on the default backend and device now, before the first
        job comes (a worker waits for the batch's planning meanwhile). A context that cannot be
        made is left for that job to fail on, with its message."""
        try:
            self._device_for(RenderJob(model=None, timeline=None)).open()
        except SkinrenderError:
            self._release_device()

    def _device_for(self, job: RenderJob) -> RenderDevice:
        from skinrender.renderer import RenderDevice

        backend, device = job.backend, node_device(job)
        if self._device is None or (self._device.backend, self._device.device) != (backend, device):
            self._release_device()
            self._device = RenderDevice(backend, device)
        return self._device
